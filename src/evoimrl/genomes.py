"""Reading and writing genomes (reinforcer weights) as plain files: ``.npz`` without pickle, or
JSON. A genome file from elsewhere can never execute code."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from evoimrl.config import Config, ConfigError
from evoimrl.learners.reinforcer import check_genome


def save_genome(path: str | Path, genome: np.ndarray, **meta: float | int | str) -> None:
    path = Path(path)
    if path.suffix == ".json":
        path.write_text(json.dumps({"genome": np.asarray(genome).tolist(), **meta}) + "\n")
    else:
        np.savez(path, genome=np.asarray(genome, dtype=np.float64),
                 **{k: np.asarray(v) for k, v in meta.items()})


def load_genome(path: str | Path, cfg: Config, arg: str = "--genome") -> np.ndarray:
    """Load the ``genome`` array of an ``.npz`` or ``.json`` file and check its shape. Any
    unreadable file is a :class:`ConfigError` naming ``arg`` and the file."""
    return check_genome_for(path, read_genome(path, arg), cfg, arg)


def check_genome_for(path: str | Path, g: np.ndarray, cfg: Config, arg: str = "--genome"
                     ) -> np.ndarray:
    try:
        return check_genome(cfg, g)
    except ConfigError as e:
        raise ConfigError(f"{arg} {path}: {e}") from None


def read_genome(path: str | Path, arg: str = "--genome") -> np.ndarray:
    """The ``genome`` array of a file, unchecked against a configuration."""
    path = Path(path)
    where = f"{arg} {path}"
    kinds = "an .npz archive with an array 'genome', or a .json object with key 'genome'"
    if path.is_dir():
        raise ConfigError(f"{where}: is a directory; expected {kinds}")
    if path.exists() and not path.is_file():  # /dev/zero, a FIFO
        raise ConfigError(f"{where}: not a regular file; expected {kinds}")
    if not path.is_file():
        raise ConfigError(f"{where}: file not found")
    try:
        head = path.open("rb").read(4)
    except OSError as e:
        raise ConfigError(f"{where}: cannot be read ({e.strerror})") from None
    if not head:
        raise ConfigError(f"{where}: the file is empty; expected {kinds}")
    if path.suffix == ".json":
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except UnicodeDecodeError:
            raise ConfigError(f"{where}: not UTF-8 text; expected {kinds}") from None
        except json.JSONDecodeError as e:
            raise ConfigError(f"{where}: not valid JSON ({e})") from None
        if not isinstance(data, dict) or "genome" not in data:
            raise ConfigError(f"{where}: JSON must be an object with key 'genome'")
        try:
            return np.asarray(data["genome"], dtype=np.float64)
        except (TypeError, ValueError):
            raise ConfigError(f"{where}: 'genome' must be a rectangular list of lists of "
                              "numbers") from None
    if head != b"PK\x03\x04":
        raise ConfigError(f"{where}: not an .npz archive (nor a .json file); expected {kinds}")
    try:
        with np.load(path, allow_pickle=False) as npz:
            if "genome" not in npz.files:
                raise ConfigError(f"{where}: no array 'genome' (has "
                                  f"{', '.join(npz.files) or 'nothing'})")
            raw = npz["genome"]
    except ConfigError:
        raise
    except ValueError as e:
        if "pickle" in str(e):  # an object array: never unpickled
            raise ConfigError(f"{where}: unreadable: 'genome' holds Python objects, not "
                              "numbers (such arrays are never loaded)") from None
        raise ConfigError(f"{where}: unreadable, damaged .npz archive") from None
    except (OSError, EOFError, zipfile.BadZipFile, KeyError) as e:
        raise ConfigError(f"{where}: unreadable, truncated or damaged .npz archive "
                          f"({type(e).__name__})") from None
    if raw.dtype.kind not in "biuf":
        raise ConfigError(f"{where}: unreadable: 'genome' must hold numbers, got dtype "
                          f"{raw.dtype}")
    return np.asarray(raw, dtype=np.float64)

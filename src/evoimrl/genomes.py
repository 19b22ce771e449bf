"""Reading and writing genomes (reinforcer weights) as plain files: ``.npz`` without pickle, or
JSON. A genome file from elsewhere can never execute code."""

from __future__ import annotations

import json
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


def load_genome(path: str | Path, cfg: Config) -> np.ndarray:
    """Load the ``genome`` array of an ``.npz`` or ``.json`` file and check its shape."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"--genome {path}: file not found")
    try:
        if path.suffix == ".json":
            data = json.loads(path.read_text())
            if not isinstance(data, dict) or "genome" not in data:
                raise ConfigError(f"--genome {path}: JSON must be an object with key 'genome'")
            g = np.asarray(data["genome"], dtype=np.float64)
        else:
            with np.load(path, allow_pickle=False) as npz:
                if "genome" not in npz.files:
                    raise ConfigError(f"--genome {path}: no array 'genome' (has "
                                      f"{', '.join(npz.files) or 'nothing'})")
                g = np.asarray(npz["genome"], dtype=np.float64)
    except ConfigError:
        raise
    except (ValueError, OSError, json.JSONDecodeError) as e:
        raise ConfigError(f"--genome {path}: unreadable ({type(e).__name__}: {e})") from None
    return check_genome(cfg, g)

"""The run directory of ``evoimrl evolve``: plain files, written so that a crash loses at most
the generation in flight.

```
RUN_DIR/
  config.toml          resolved configuration (every field)
  run.json             run seed, evoimrl version, task names
  generations.csv      generation, best, mean, median, std, wall_s
  individuals.csv      generation, index, parent, fitness, seed (of the first lifetime), one
                       column of successes per task (summed over evolution.lifetimes_per_genome)
  genomes/gen_0000.npz genomes (P, N, D), fitness, successes, parent, seed of one generation
  best.npz, best.json  the best genome so far, with fitness, generation, index and seed
  checkpoint.json      completed generations; written last, atomically, after each generation
  figures/, report.html  written by ``evoimrl figures`` and ``evoimrl report`` (not by evolve)
```
All tables are rebuilt from the per-generation ``.npz`` files and replaced atomically, so they
never hold a half-written row. Nothing is read with pickle.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import secrets
import tomllib
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from evoimrl.config import Config, ConfigError

CHECKPOINT = "checkpoint.json"


def atomic_write(path: Path, data: bytes | str) -> None:
    """Write to a temporary file in the same directory, fsync, then rename over ``path``.
    The temporary file is created like any file ``open`` creates (mode 0666 less the umask),
    so a run directory can be shared like any other."""
    raw = data.encode() if isinstance(data, str) else data
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)
    while True:
        tmp = path.parent / f".{path.name}.{secrets.token_hex(6)}.tmp"
        try:
            fd = os.open(tmp, flags, 0o666)
            break
        except FileExistsError:
            continue
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(raw)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def config_digest(config_toml: str, seed: int) -> str:
    return hashlib.sha256(f"{seed}\n{config_toml}".encode()).hexdigest()


@dataclass(frozen=True)
class Generation:
    genomes: np.ndarray  # (P, N, D)
    fitness: np.ndarray  # (P,)
    successes: np.ndarray  # (P, T)
    parent: np.ndarray  # (P,) index in the previous generation, -1 for the first
    seed: np.ndarray  # (P,) lifetime seeds
    wall_s: float


BEST_FILES = ("best.npz", "best.json")


class RunDir:
    """One run directory: where each file lives, how it is written and how it is read. Nothing
    else in evoimrl builds a path inside a run directory. ``label`` names the argument that gave
    the directory in error messages (``RUN_DIR``, ``--resume``)."""

    def __init__(self, path: str | Path, label: str = "RUN_DIR") -> None:
        self.path = Path(path)
        self.label = label
        # per generation: its lines of generations.csv and individuals.csv, and its best
        # (fitness, index); a generation is read once, so a table costs O(its new rows)
        self._lines: dict[int, tuple[str, str, tuple[float, int]]] = {}

    @classmethod
    def of_best_file(cls, path: str | Path) -> RunDir | None:
        """The run directory whose ``best.npz`` / ``best.json`` is ``path``, or ``None``."""
        path = Path(path)
        parent = path.parent
        if path.name in BEST_FILES and (parent / "config.toml").is_file() and (
                parent / "run.json").is_file():
            return cls(parent, "--genome")
        return None

    @property
    def genomes_dir(self) -> Path:
        return self.path / "genomes"

    @property
    def figures_dir(self) -> Path:
        """Where ``evoimrl figures`` and ``evoimrl report`` draw by default."""
        return self.path / "figures"

    @property
    def report_file(self) -> Path:
        return self.path / "report.html"

    def gen_file(self, g: int) -> Path:
        return self.genomes_dir / f"gen_{g:04d}.npz"

    # --- creation and resumption ---
    def check_new(self) -> None:
        if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
            raise ConfigError(f"--out {self.path}: exists and is not an empty directory; use "
                              f"--resume {self.path} to continue it, or another --out")

    def check_resumable(self, config_toml: str, seed: int) -> int:
        """The number of completed generations, if this run can go on with this config.

        The same configuration is the same text, or the run's own ``config.toml`` (the one
        its checkpoint was written with) read as the same :class:`~evoimrl.config.Config`:
        a field added to evoimrl since the run began reads as its default, so a run begun
        before it goes on (its ``config.toml`` is then rewritten in today's form). This
        relies on the project's rule that a new field's default is the behaviour before it
        (docs/model.md: every deviation or extension is a field, off by default)."""
        ck = self.read_checkpoint()
        if ck["config_sha256"] != config_digest(config_toml, seed) and not self._reads_as(
                config_toml, seed, ck["config_sha256"]):
            raise ConfigError(f"{self._where()}: the configuration or seed differs from "
                              "the run's (config.toml, run.json); drop --set/--preset/--seed or "
                              "use another --out")
        return int(ck["completed_generations"])

    def _reads_as(self, config_toml: str, seed: int, digest: str) -> bool:
        """Whether the run's own config.toml (``digest``) and ``config_toml`` read as the
        same configuration; if so, config.toml and the checkpoint take ``config_toml``."""
        from evoimrl.config import config_from_dict

        try:
            saved = (self.path / "config.toml").read_text()
            if config_digest(saved, seed) != digest or config_from_dict(
                    tomllib.loads(saved)) != config_from_dict(tomllib.loads(config_toml)):
                return False
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, ConfigError):
            return False
        try:  # the checkpoint first: after a crash between the two, the old config.toml
            # still reads as the checkpoint's configuration, so the run still resumes
            self.write_checkpoint(int(self.read_checkpoint()["completed_generations"]),
                                  config_toml, seed)
            atomic_write(self.path / "config.toml", config_toml)
        except OSError as e:
            raise ConfigError(f"{self._where()}: cannot bring config.toml up to date "
                              f"({e.strerror})") from None
        return True

    def create(self, config_toml: str, seed: int, meta: dict[str, Any]) -> None:
        self.check_new()
        self.genomes_dir.mkdir(parents=True, exist_ok=True)
        atomic_write(self.path / "config.toml", config_toml)
        atomic_write(self.path / "run.json", json.dumps({"seed": seed, **meta}, indent=2) + "\n")
        self.write_checkpoint(0, config_toml, seed)

    def has_checkpoint(self) -> bool:
        """Whether the run was created (and can be resumed)."""
        return (self.path / CHECKPOINT).is_file()

    def read_checkpoint(self) -> dict[str, Any]:
        f = self.path / CHECKPOINT
        if not f.is_file():
            raise ConfigError(f"{self._where()}: no {CHECKPOINT} (not a run directory?)")
        try:
            ck = json.loads(f.read_text(encoding="utf-8"))
            int(ck["completed_generations"])
            str(ck["config_sha256"])
            int(ck["seed"])
        except (ValueError, KeyError, TypeError) as e:
            raise ConfigError(f"{self._where()}: {CHECKPOINT} is corrupt ({e})") from None
        return ck

    def saved_config(self) -> str:
        return self._read_text("config.toml")

    # --- readers (every error is a ConfigError naming the file) ---
    def _where(self) -> str:
        return f"{self.label} {self.path}"

    def _read_text(self, name: str) -> str:
        f = self.path / name
        if not self.path.is_dir():
            raise ConfigError(f"{self._where()}: not a directory, so no {name} (give an "
                              "evoimrl evolve run directory)")
        if not f.is_file():
            raise ConfigError(f"{self._where()}: no {name} (not a run directory, or no "
                              "generation finished yet)")
        try:
            return f.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as e:
            raise ConfigError(f"{self._where()}: {name} is unreadable "
                              f"({type(e).__name__})") from None

    def _read_json(self, name: str, keys: tuple[str, ...]) -> dict[str, Any]:
        try:
            data = json.loads(self._read_text(name))
            if not isinstance(data, dict) or any(k not in data for k in keys):
                raise ValueError(f"needs keys {', '.join(keys)}")
        except ValueError as e:
            raise ConfigError(f"{self._where()}: {name} is corrupt ({e})") from None
        return data

    def read_config(self) -> Config:
        """The run's resolved configuration (config.toml)."""
        from evoimrl.config import config_from_dict

        text = self._read_text("config.toml")  # its errors name the run directory already
        try:
            return config_from_dict(tomllib.loads(text))
        except tomllib.TOMLDecodeError as e:
            raise ConfigError(f"{self._where()}: config.toml is not valid TOML ({e})") from None
        except ConfigError as e:
            raise ConfigError(f"{self._where()}: config.toml: {e}") from None

    def read_run_info(self) -> dict[str, Any]:
        """run.json: run seed, evoimrl version, task names."""
        return self._read_json("run.json", ("seed",))

    def read_seed(self) -> int:
        """The run seed (run.json)."""
        data = self.read_run_info()
        try:
            return int(data["seed"])
        except (TypeError, ValueError):
            raise ConfigError(f"{self._where()}: run.json is corrupt (seed "
                              f"{data['seed']!r})") from None

    def read_best(self) -> dict[str, Any]:
        """best.json: fitness, generation, index, lifetime seed, successes, genome."""
        data = self._read_json("best.json", ("fitness", "generation", "index", "seed", "genome"))
        try:
            data["genome"] = np.asarray(data["genome"], dtype=np.float64)
            data["seed"] = int(data["seed"])
            data["fitness"] = float(data["fitness"])
        except (TypeError, ValueError) as e:
            raise ConfigError(f"{self._where()}: best.json is corrupt ({e})") from None
        return data

    def read_generations(self) -> dict[str, np.ndarray]:
        """generations.csv as arrays: best, mean, median, std per generation."""
        text = self._read_text("generations.csv")
        try:
            rows = list(csv.DictReader(io.StringIO(text)))
            return {k: np.array([float(r[k]) for r in rows])
                    for k in ("best", "mean", "median", "std")}
        except (KeyError, TypeError, ValueError) as e:
            raise ConfigError(f"{self._where()}: generations.csv is corrupt "
                              f"({type(e).__name__}: {e})") from None

    def best_replay(self) -> tuple[Config, np.ndarray, int, dict[str, Any]]:
        """(config, best genome, its lifetime seed, best.json) to replay the best individual."""
        from evoimrl.genomes import check_genome

        cfg = self.read_config()
        best = self.read_best()
        try:
            genome = check_genome(cfg, best["genome"])
        except ConfigError as e:
            raise ConfigError(f"{self._where()}: best.json: {e}") from None
        return cfg, genome, best["seed"], best

    def write_checkpoint(self, completed: int, config_toml: str, seed: int) -> None:
        atomic_write(self.path / CHECKPOINT, json.dumps({
            "completed_generations": completed, "seed": seed,
            "config_sha256": config_digest(config_toml, seed)}) + "\n")

    # --- generations ---
    def save_generation(self, g: int, gen: Generation) -> None:
        buf = io.BytesIO()
        np.savez(buf, genomes=gen.genomes, fitness=gen.fitness, successes=gen.successes,
                 parent=gen.parent, seed=gen.seed, wall_s=np.float64(gen.wall_s))
        atomic_write(self.gen_file(g), buf.getvalue())
        self._lines[g] = _generation_lines(g, gen)

    def load_generation(self, g: int) -> Generation:
        f = self.gen_file(g)
        try:
            with np.load(f, allow_pickle=False) as z:
                return Generation(z["genomes"], z["fitness"], z["successes"], z["parent"],
                                  z["seed"], float(z["wall_s"]))
        except (OSError, EOFError, KeyError, ValueError, zipfile.BadZipFile) as e:
            raise ConfigError(f"{self._where()}: genomes/{f.name} is missing or corrupt "
                              f"({type(e).__name__})") from None

    def write_tables(self, completed: int, task_names: list[str]) -> None:
        """Rebuild generations.csv, individuals.csv and best.* from generations 0..completed-1.
        Each generation's file is read once per RunDir for its lines (not at all when this
        RunDir saved it), and the best generation's again for best.npz, so a long run's
        tables do not cost more with every generation."""
        for g in range(completed):
            if g not in self._lines:
                self._lines[g] = _generation_lines(g, self.load_generation(g))
        lines = [self._lines[g] for g in range(completed)]
        atomic_write(self.path / "generations.csv",
                     "generation,best,mean,median,std,wall_s\n"
                     + "".join(row for row, _, _ in lines))
        out = io.StringIO()
        csv.writer(out, lineterminator="\n").writerow(
            ["generation", "index", "parent", "fitness", "seed",
             *[f"successes_{t}" for t in task_names]])
        atomic_write(self.path / "individuals.csv",
                     out.getvalue() + "".join(rows for _, rows, _ in lines))
        # best so far: highest fitness, earliest generation and index on ties
        best = max(((fit, -g, -i) for g, (_, _, (fit, i)) in enumerate(lines)), default=None)
        if best is not None:
            fit, g, i = best[0], -best[1], -best[2]
            gen = self.load_generation(g)
            buf = io.BytesIO()
            np.savez(buf, genome=gen.genomes[i], fitness=np.float64(fit), generation=g, index=i,
                     seed=gen.seed[i])
            atomic_write(self.path / "best.npz", buf.getvalue())
            atomic_write(self.path / "best.json", json.dumps({
                "fitness": fit, "generation": g, "index": i, "seed": int(gen.seed[i]),
                "successes": gen.successes[i].astype(int).tolist(),
                "genome": gen.genomes[i].tolist()}) + "\n")


def _generation_lines(g: int, gen: Generation) -> tuple[str, str, tuple[float, int]]:
    """Generation g's line of generations.csv, its lines of individuals.csv, and its best
    individual (fitness, index: the first of equal ones)."""
    f = gen.fitness
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow([g, _num(f.max()), _num(f.mean()), _num(np.median(f)), _num(f.std()),
                f"{gen.wall_s:.3f}"])
    row = out.getvalue()
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    for i in range(len(f)):
        w.writerow([g, i, int(gen.parent[i]), _num(f[i]), int(gen.seed[i]),
                    *[int(s) for s in gen.successes[i]]])
    i = int(np.argmax(f))  # the first of the largest
    return row, out.getvalue(), (float(f[i]), i)


def _num(x: float) -> str:
    return repr(float(x))

"""The lifetime kernels compiled ahead of time, into a Python extension module of their own.

A process that calls a kernel through numba sets up numba's compiler (LLVM's code generator,
numba's run-time module compiled in the process) and keeps the kernel's LLVM module parsed
in memory: about 75 MiB more per process than the kernel's machine code needs
(docs/performance.md). :func:`build` (run by ``python -m evoimrl.lifetime.warm``, so by
``make install``) links the kernels numba has compiled into its cache into one extension
module with ``numba.pycc``, for the processor numba compiles for; :func:`kernel` gives a
process that module's function for a call's argument types, so that GA and study workers,
and ``evoimrl lifetime``, never set up numba's compiler. Lives are the same bit for bit
either way (tests/test_aot.py).

The module is used only if its stamp matches this process (:func:`stamp`): the SHA-256 of
``kernels.py`` and of this file as this process imported them (and the files still so), the
versions of numba, llvmlite, numpy and Python, and the target numba's cache keys its machine
code on (triple, CPU name and features: ``NUMBA_CPU_NAME`` and ``NUMBA_CPU_FEATURES`` when
set, else the host's); otherwise, with ``EVOIMRL_AOT=0``, or for argument types it was not
built for, numba's kernel runs, as before.

Where: a folder per target and versions (:func:`directory`) under ``EVOIMRL_AOT_DIR``, or
``NUMBA_CACHE_DIR``/evoimrl_aot, or ``__pycache__``/evoimrl_aot beside ``kernels.py`` (where
numba keeps the kernels' cache; the user's cache for an install that cannot be written:
:func:`roots`), so that machines of several kinds can share one. In it a
JSON stamp (no pickle) naming the module file, whose name carries its SHA-256 and which is
never overwritten.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib.machinery
import importlib.util
import json
import os
import shutil
import sys
import tempfile
import time
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from evoimrl.lifetime import kernels as K

try:
    import fcntl  # one build at a time in a folder
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None

AOT_ENV = "EVOIMRL_AOT"  # "0": never use the module (numba's kernels run)
DIR_ENV = "EVOIMRL_AOT_DIR"
MODULE = "evoimrl_lifetime_aot"
STAMP = "stamp.json"
FORMAT = 2
KERNELS = ("lifetime_kernel", "lifetime_lanes")  # the kernels the module exports
BUILDS_KEPT_S = 3600.0  # a build folder left this long (a killed build) is removed


def _sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _source_files() -> dict[str, Path]:
    return {"kernels.py": Path(K.__file__), "aot.py": Path(__file__)}


# the sources as this process imported them: the code its numba kernels and forwarders are
SOURCES = {name: _sha256(path) for name, path in _source_files().items()}

_modules: dict[str, tuple[Any, dict[str, str]] | str] = {}  # folder -> (module, exports) or why not


def enabled() -> bool:
    """Whether ``EVOIMRL_AOT`` lets the module be used (anything but ``0``)."""
    return os.environ.get(AOT_ENV, "1").strip() != "0"


@contextlib.contextmanager
def numba_only() -> Iterator[None]:
    """``EVOIMRL_AOT=0`` in this block, for this process and those it starts: numba's kernels,
    loaded (or compiled) into its cache, not a module's."""
    held = os.environ.get(AOT_ENV)
    os.environ[AOT_ENV] = "0"
    try:
        yield
    finally:
        if held is None:
            os.environ.pop(AOT_ENV, None)
        else:
            os.environ[AOT_ENV] = held


def target() -> tuple[str, str, str]:
    """(triple, CPU name, features) numba's JIT compiles for and keys its cache on."""
    from numba.core.registry import cpu_target

    triple, cpu, features = cpu_target.target_context.codegen().magic_tuple()
    return str(triple), str(cpu), str(features)


def machine() -> dict[str, Any]:
    """What a module is built for apart from the sources: versions and :func:`target`, and
    where ``kernels.py`` is (one checkout's module is not another's)."""
    import llvmlite
    import numba
    import numpy

    return {"numba": numba.__version__, "llvmlite": llvmlite.__version__,
            "numpy": numpy.__version__, "python": sys.version, "target": list(target()),
            "kernels_path": str(Path(K.__file__).resolve())}


def stamp() -> dict[str, Any]:
    """What a module must have been built from to be used in this process: :func:`machine`
    and :data:`SOURCES`."""
    return {"format": FORMAT, **machine(), "sources": dict(SOURCES)}


def roots() -> list[Path]:
    """Where the modules' folders may be, in order (see the module's docstring):
    ``EVOIMRL_AOT_DIR`` alone if set, else ``NUMBA_CACHE_DIR``/evoimrl_aot alone if set, else
    the ``__pycache__``/evoimrl_aot beside ``kernels.py`` and then, for an install that
    cannot be written, the user's cache (``XDG_CACHE_HOME`` or ~/.cache, /evoimrl/aot), as
    numba falls back to a cache of the user's."""
    own = os.environ.get(DIR_ENV, "").strip()
    if own:
        return [Path(own)]
    cache = os.environ.get("NUMBA_CACHE_DIR", "").strip()
    if cache:
        return [Path(cache) / "evoimrl_aot"]
    user = os.environ.get("XDG_CACHE_HOME", "").strip() or str(Path.home() / ".cache")
    return [Path(K.__file__).parent / "__pycache__" / "evoimrl_aot",
            Path(user) / "evoimrl" / "aot"]


def _writable(path: Path) -> bool:
    """Whether ``path``, or the nearest folder above it that exists, can be written."""
    while not path.exists() and path.parent != path:
        path = path.parent
    return os.access(path, os.W_OK)


def root() -> Path:
    """The first of :func:`roots` that holds this machine's module (a stamp), else the first
    that can be written, else the first."""
    found = roots()
    name = _folder_name()
    for r in found:
        if (r / name / STAMP).is_file():
            return r
    return next((r for r in found if _writable(r)), found[0])


def _folder_name() -> str:
    key = hashlib.sha256(json.dumps(machine(), sort_keys=True).encode()).hexdigest()[:16]
    return f"aot-{key}"


def directory() -> Path:
    """This machine's folder under :func:`root`: one per :func:`machine`."""
    return root() / _folder_name()


def _changed_sources() -> list[str]:
    """The sources whose file is no longer what this process imported."""
    return [name for name, path in _source_files().items() if _sha256(path) != SOURCES[name]]


def _signature_key(types: tuple) -> str:
    return repr(tuple(str(t) for t in types))


def _forwarders() -> dict[str, Any]:
    """Plain functions calling each kernel of :data:`KERNELS`, for ``pycc`` to compile: the
    kernel is then compiled (linked from numba's cache) with its own options, as numba's."""

    def lifetime_kernel(w, L, experts):
        return K.lifetime_kernel(w, L, experts)

    def lifetime_lanes(w, lanes, experts, D, E, T, US, active):
        return K.lifetime_lanes(w, lanes, experts, D, E, T, US, active)

    return {"lifetime_kernel": lifetime_kernel, "lifetime_lanes": lifetime_lanes}


def build(out: Path | None = None, quiet: bool = False) -> Path | None:
    """Build the module into ``out`` (default :func:`directory`) from every signature of the
    kernels in numba's cache that ``python -m evoimrl.lifetime.warm`` compiles (loaded from
    the cache, not compiled). Returns the stamp's path, or None, after one line on stderr
    saying why, when it could not be built (no ``numba.pycc`` or setuptools, no C compiler,
    a folder it cannot write, the sources edited during the build): numba's kernels then
    run, as before. The stamp names the new module only once it is complete."""
    out = Path(out) if out is not None else directory()
    t0 = time.perf_counter()
    try:
        exports = _build(out)
    except Exception as e:  # noqa: BLE001 - numba's kernels still serve
        reason = (str(e).strip().splitlines() or [type(e).__name__])[-1]
        print(f"evoimrl: the ahead-of-time lifetime kernels were not built ({reason}); "
              "numba's kernels will run (about 75 MiB more per process)", file=sys.stderr,
              flush=True)
        return None
    if exports is None:
        print("evoimrl: no lifetime kernel in numba's cache to build ahead of time "
              "(python -m evoimrl.lifetime.warm compiles them)", file=sys.stderr, flush=True)
        return None
    _modules.pop(str(out), None)
    if not quiet:
        print(f"evoimrl: {len(exports)} lifetime kernel(s) built ahead of time into {out} "
              f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)
    return out / STAMP


def _loaded_signatures() -> list[tuple[str, Any]]:
    """(kernel name, full signature) of every kernel of :data:`KERNELS` this process has
    loaded or compiled."""
    found = []
    for name in KERNELS:
        disp = getattr(K, name)
        for args in disp.signatures:
            found.append((name, disp.overloads[args].signature))
    return found


def _compiler() -> str | None:
    """The C compiler ``pycc`` will call (``CC``, else Python's own), checked to exist before
    any work: pycc compiles numba's helper C sources into the module. None where Python
    names none (Windows: setuptools finds MSVC itself)."""
    import shlex
    import sysconfig

    cc = os.environ.get("CC") or sysconfig.get_config_var("CC")
    if not cc:
        return None
    program = (shlex.split(cc) or ["cc"])[0]
    if shutil.which(program) is None:
        raise RuntimeError(f"no C compiler: {program!r} not found (CC or Python's own)")
    return program


@contextlib.contextmanager
def _locked(out: Path) -> Iterator[None]:
    """One build at a time in ``out`` (without ``fcntl``, no lock)."""
    if fcntl is None:  # pragma: no cover - not POSIX
        yield
        return
    with open(out / ".build.lock", "a") as lock:
        fcntl.flock(lock.fileno(), fcntl.LOCK_EX)
        yield


@contextlib.contextmanager
def _features(features: str) -> Iterator[None]:
    """pycc's code generator given ``features`` (numba's JIT's), not only those its CPU name
    implies: a machine that hides some of a CPU's features (a virtual machine's AVX-512, say)
    must not get instructions it cannot run."""
    from numba.core import codegen

    cls = getattr(codegen, "AOTCPUCodegen", None)
    if cls is None or not hasattr(cls, "_customize_tm_features"):
        raise RuntimeError("this numba's pycc cannot be given the processor's features")
    held = cls.__dict__.get("_customize_tm_features")
    cls._customize_tm_features = lambda self: features
    try:
        yield
    finally:
        if held is None:
            del cls._customize_tm_features
        else:
            cls._customize_tm_features = held


def _remove_old(out: Path, keep: str) -> None:
    """Modules no stamp names any more, and build folders left by a killed build."""
    now = time.time()
    for p in out.iterdir():
        try:
            if p.name.startswith(MODULE + "-") and p.name != keep:
                p.unlink()  # a process using it keeps its pages
            elif p.name.startswith(".aot-build-") and now - p.stat().st_mtime > BUILDS_KEPT_S:
                shutil.rmtree(p, ignore_errors=True)
        except OSError:
            pass


def _build(out: Path) -> dict[str, str] | None:
    from evoimrl.lifetime import warm

    changed = _changed_sources()
    if changed:
        raise RuntimeError(f"{', '.join(changed)} changed since this process imported it")
    _compiler()
    out.mkdir(parents=True, exist_ok=True)
    with _locked(out):
        for n in warm.default_numbers(cores=2):  # every kernel warm compiles
            if warm.kernel_cached(n) is True:
                warm.warm_up(n)  # loaded from numba's cache (numba's, not a module's)
        signatures = _loaded_signatures()
        if not signatures:
            return None
        record = stamp()
        _, cpu, features = record["target"]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # numba's notice that pycc is deprecated
            from numba.pycc import CC
        build_dir = Path(tempfile.mkdtemp(prefix=".aot-build-", dir=out))
        try:
            cc = CC(MODULE)
            cc.output_dir = str(build_dir)
            cc.target_cpu = cpu
            cc.verbose = False
            forward = _forwarders()
            exports: dict[str, str] = {}
            for name, sig in signatures:
                key = _signature_key((name, *sig.args))
                export = f"{name}_{hashlib.sha256(key.encode()).hexdigest()[:16]}"
                cc.export(export, sig)(forward[name])
                exports[key] = export
            with warnings.catch_warnings(), _features(features):
                warnings.simplefilter("ignore")
                cc.compile()
            built = [p for p in build_dir.iterdir() if p.name.startswith(MODULE + ".")]
            if len(built) != 1:
                raise RuntimeError(f"pycc left {len(built)} modules in {build_dir}")
            changed = _changed_sources()
            if changed:
                raise RuntimeError(f"{', '.join(changed)} changed during the build")
            digest = _sha256(built[0])
            so = out / f"{MODULE}-{digest[:16]}{built[0].name[len(MODULE):]}"
            os.replace(built[0], so)
            record.update(module=so.name, module_sha256=digest, exports=exports,
                          built=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()))
            tmp = build_dir / STAMP
            tmp.write_text(json.dumps(record, indent=1) + "\n")
            os.replace(tmp, out / STAMP)
        finally:
            shutil.rmtree(build_dir, ignore_errors=True)
        _remove_old(out, so.name)
    return exports


def status(where: Path | None = None) -> str:
    """One line: whether the module in ``where`` (default :func:`directory`) is used in this
    process, and if not, why."""
    if not enabled():
        return f"not used: {AOT_ENV}=0"
    try:
        where = Path(where) if where is not None else directory()
    except Exception as e:  # noqa: BLE001 - a status must not fail
        return f"not used: {type(e).__name__}: {e}"
    found = _load(where)
    if isinstance(found, str):
        return f"not used: {found}"
    return f"used: {where} ({len(found[1])} signatures)"


def _check(where: Path) -> dict[str, Any] | str:
    """The stamp in ``where`` if its module can be used here, else why not."""
    path = where / STAMP
    try:
        record = json.loads(path.read_text())
    except FileNotFoundError:
        return f"not built ({path} missing; python -m evoimrl.lifetime.warm builds it)"
    except (OSError, ValueError) as e:
        return f"{path}: unreadable ({e})"
    if not isinstance(record, dict) or record.get("format") != FORMAT:
        return f"{path}: not a stamp of format {FORMAT}"
    here = stamp()
    stale = [k for k, v in here.items() if record.get(k) != v]
    if stale:
        return (f"built for another {', '.join(stale)} (python -m evoimrl.lifetime.warm "
                "rebuilds it)")
    changed = _changed_sources()
    if changed:
        return f"{', '.join(changed)} changed since this process imported it"
    so = where / str(record.get("module", ""))
    if not so.is_file() or _sha256(so) != record.get("module_sha256"):
        return f"{so} is not the module its stamp names"
    if not isinstance(record.get("exports"), dict):
        return f"{path}: no exports"
    return record


def _load(where: Path) -> tuple[Any, dict[str, str]] | str:
    """The module in ``where`` and its exports, or why not (read once per process)."""
    key = str(where)
    if key not in _modules:
        try:
            record = _check(where)
            if isinstance(record, dict):
                so = where / record["module"]
                loader = importlib.machinery.ExtensionFileLoader(MODULE, str(so))
                spec = importlib.util.spec_from_file_location(MODULE, so, loader=loader)
                module = importlib.util.module_from_spec(spec)
                loader.exec_module(module)
                record = (module, record["exports"])
        except Exception as e:  # noqa: BLE001 - numba's kernels still serve
            record = f"cannot be loaded ({type(e).__name__}: {e})"
        _modules[key] = record
    return _modules[key]


def kernel(name: str, args: tuple) -> Any | None:
    """The ahead-of-time compiled function for the kernel ``name`` (one of
    :data:`KERNELS`) and these arguments' types, or None (numba's kernel must run): not
    enabled, not built, built from other sources or for another machine, not loadable, or
    not for these types."""
    if not enabled():
        return None
    try:
        found = _load(directory())
        if isinstance(found, str):
            return None
        module, exports = found
        import numba

        export = exports.get(_signature_key((name, *(numba.typeof(a) for a in args))))
        return None if export is None else getattr(module, export, None)
    except Exception:  # noqa: BLE001 - numba's kernels still serve
        return None


def main(argv: list[str] | None = None) -> int:
    from evoimrl.errors import OneLineParser

    p = OneLineParser(prog="python -m evoimrl.lifetime.aot",
                      description="Build the lifetime kernels ahead of time from numba's "
                      "cache (python -m evoimrl.lifetime.warm does it after compiling), or "
                      "say whether the built module is used.")
    p.add_argument("--status", action="store_true",
                   help="only say whether the module would be used here, and why not")
    args = p.parse_args(argv)
    if args.status:
        print(status())
        return 0
    return 0 if build() is not None else 1


if __name__ == "__main__":
    sys.exit(main())

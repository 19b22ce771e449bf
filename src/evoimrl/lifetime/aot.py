"""The lifetime kernels compiled ahead of time, into a Python extension module of their own.

A process that calls a kernel through numba sets up numba's compiler (LLVM's code generator,
numba's run-time module compiled in the process) and keeps the kernel's LLVM module parsed
in memory: about 80 MB more per process than the kernel's machine code needs
(docs/performance.md). :func:`build` (run by ``python -m evoimrl.lifetime.warm``, so by
``make install``) links the kernels numba has compiled into its cache into one extension
module with ``numba.pycc``, for this machine's processor; :func:`kernel` gives a process
that module's function for a call's argument types, so that GA and study workers, and
``evoimrl lifetime``, never set up numba's compiler. The module is used only if it was
built from the current ``kernels.py`` by the same numba, llvmlite and Python for the same
processor (:func:`stamp`); otherwise, or with ``EVOIMRL_AOT=0``, or for argument types it
was not built for, numba's kernel runs, as before. Lives are the same bit for bit either way
(tests/test_aot.py).

Where: ``EVOIMRL_AOT_DIR``, or ``NUMBA_CACHE_DIR``/evoimrl_aot, or the ``__pycache__``
beside ``kernels.py`` (where numba keeps the kernels' cache). A ``.so`` and a JSON stamp that
names it, its SHA-256 and the signatures it exports (no pickle).
"""

from __future__ import annotations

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
from pathlib import Path
from typing import Any

AOT_ENV = "EVOIMRL_AOT"  # "0": never use the module (numba's kernels run)
DIR_ENV = "EVOIMRL_AOT_DIR"
MODULE = "evoimrl_lifetime_aot"
STAMP = MODULE + ".json"
FORMAT = 1
# the kernels the module exports: name -> number of arguments
KERNELS = {"lifetime_kernel": 3, "lifetime_lanes": 8}

_modules: dict[str, tuple[Any, dict[str, str]] | None] = {}  # directory -> (module, exports)


def enabled() -> bool:
    """Whether ``EVOIMRL_AOT`` lets the module be used (anything but ``0``)."""
    return os.environ.get(AOT_ENV, "1").strip() != "0"


def directory() -> Path:
    """Where the module is built and looked for (see the module's docstring)."""
    own = os.environ.get(DIR_ENV, "").strip()
    if own:
        return Path(own)
    cache = os.environ.get("NUMBA_CACHE_DIR", "").strip()
    if cache:
        return Path(cache) / "evoimrl_aot"
    from evoimrl.lifetime import kernels

    return Path(kernels.__file__).parent / "__pycache__"


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def stamp() -> dict[str, Any]:
    """What a module must have been built from to be used in this process: the SHA-256 of
    ``kernels.py``, the versions of numba, llvmlite and Python, and the processor as numba's
    cache names it (target triple, CPU name and features)."""
    import llvmlite
    import llvmlite.binding as llvm
    import numba

    from evoimrl.lifetime import kernels

    return {"format": FORMAT, "kernels_sha256": _sha256(Path(kernels.__file__)),
            "numba": numba.__version__, "llvmlite": llvmlite.__version__,
            "python": sys.version, "triple": llvm.get_process_triple(),
            "cpu": llvm.get_host_cpu_name(), "features": llvm.get_host_cpu_features().flatten()}


def _signature_key(types: tuple) -> str:
    return repr(tuple(str(t) for t in types))


def _forwarders() -> dict[str, Any]:
    """Plain functions calling each kernel of :data:`KERNELS`, for ``pycc`` to compile: the
    kernel is then compiled (linked from numba's cache) with its own options, as numba's."""
    from evoimrl.lifetime import kernels as K

    def lifetime_kernel(w, L, experts):
        return K.lifetime_kernel(w, L, experts)

    def lifetime_lanes(w, lanes, experts, D, E, T, US, active):
        return K.lifetime_lanes(w, lanes, experts, D, E, T, US, active)

    return {"lifetime_kernel": lifetime_kernel, "lifetime_lanes": lifetime_lanes}


def build(out: Path | None = None, quiet: bool = False) -> Path | None:
    """Build the module into ``out`` (default :func:`directory`) from every signature of the
    kernels loaded in this process or listed in numba's cache, for the kernels ``python -m
    evoimrl.lifetime.warm`` compiles (they are loaded from the cache, not compiled, when
    there). Returns the stamp's path, or None, after one line on stderr saying why, when it
    could not be built (no ``numba.pycc``, no C compiler, a directory it cannot write): numba's
    kernels then run, as before. The module and its stamp replace the old ones only once both
    are complete."""
    out = Path(out) if out is not None else directory()
    t0 = time.perf_counter()
    try:
        exports = _build(out)
    except Exception as e:  # noqa: BLE001 - the JIT kernels still serve
        reason = (str(e).strip().splitlines() or [type(e).__name__])[-1]
        print(f"evoimrl: the ahead-of-time lifetime kernels were not built ({reason}); "
              "numba's kernels will run (about 80 MB more per process)", file=sys.stderr,
              flush=True)
        return None
    if exports is None:
        if not quiet:
            print("evoimrl: no lifetime kernel in numba's cache to build ahead of time",
                  file=sys.stderr, flush=True)
        return None
    _modules.pop(str(out), None)
    if not quiet:
        print(f"evoimrl: {len(exports)} lifetime kernel(s) built ahead of time into {out} "
              f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)
    return out / STAMP


def _loaded_signatures() -> list[tuple[str, Any]]:
    """(kernel name, full signature) of every kernel of :data:`KERNELS` this process has
    loaded or compiled."""
    from evoimrl.lifetime import kernels as K

    found = []
    for name in KERNELS:
        disp = getattr(K, name)
        for args in disp.signatures:
            found.append((name, disp.overloads[args].signature))
    return found


def _compiler() -> str:
    """The C compiler ``pycc`` will call (``CC``, else Python's own), checked to exist before
    any work: pycc compiles numba's helper C sources into the module."""
    import shlex
    import sysconfig

    cc = os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc"
    program = (shlex.split(cc) or ["cc"])[0]
    if shutil.which(program) is None:
        raise RuntimeError(f"no C compiler: {program!r} not found (CC or Python's own)")
    return program


def _build(out: Path) -> dict[str, str] | None:
    from evoimrl.lifetime import warm

    _compiler()
    out.mkdir(parents=True, exist_ok=True)
    held = os.environ.get(AOT_ENV)
    os.environ[AOT_ENV] = "0"  # numba's kernels, not an older module's
    try:
        for n in warm.default_numbers():
            if warm.kernel_cached(n) is True:
                warm.warm_up(n)  # loaded from numba's cache
    finally:
        if held is None:
            del os.environ[AOT_ENV]
        else:
            os.environ[AOT_ENV] = held
    signatures = _loaded_signatures()
    if not signatures:
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numba's notice that pycc is deprecated
        from numba.pycc import CC
    build_dir = Path(tempfile.mkdtemp(prefix=".aot-build-", dir=out))
    try:
        cc = CC(MODULE)
        cc.output_dir = str(build_dir)
        cc.target_cpu = "host"
        cc.verbose = False
        forward = _forwarders()
        exports: dict[str, str] = {}
        for i, (name, sig) in enumerate(signatures):
            export = f"{name}_{i}"
            cc.export(export, sig)(forward[name])
            exports[_signature_key((name, *sig.args))] = export
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            cc.compile()
        built = [p for p in build_dir.iterdir() if p.name.startswith(MODULE + ".")
                 and p.suffix in (".so", ".pyd")]
        if len(built) != 1:
            raise RuntimeError(f"pycc left {len(built)} modules in {build_dir}")
        so = out / built[0].name
        os.replace(built[0], so)
        record = {**stamp(), "module": so.name, "module_sha256": _sha256(so),
                  "exports": exports, "built": time.strftime("%Y-%m-%dT%H:%M:%SZ",
                                                             time.gmtime())}
        tmp = build_dir / STAMP
        tmp.write_text(json.dumps(record, indent=1) + "\n")
        os.replace(tmp, out / STAMP)
    finally:
        shutil.rmtree(build_dir, ignore_errors=True)
    return exports


def status(where: Path | None = None) -> str:
    """One line: whether the module in ``where`` (default :func:`directory`) would be used
    in this process, and if not, why."""
    where = Path(where) if where is not None else directory()
    if not enabled():
        return f"not used: {AOT_ENV}=0"
    reason = _check(where)
    if isinstance(reason, str):
        return f"not used: {reason}"
    return f"used: {where / reason['module']} ({len(reason['exports'])} signatures)"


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
    so = where / str(record.get("module", ""))
    if not so.is_file() or _sha256(so) != record.get("module_sha256"):
        return f"{so} is not the module its stamp names"
    if not isinstance(record.get("exports"), dict):
        return f"{path}: no exports"
    return record


def _load(where: Path) -> tuple[Any, dict[str, str]] | None:
    key = str(where)
    if key not in _modules:
        record = _check(where)
        module = None
        if isinstance(record, dict):
            so = where / record["module"]
            loader = importlib.machinery.ExtensionFileLoader(MODULE, str(so))
            spec = importlib.util.spec_from_file_location(MODULE, so, loader=loader)
            try:
                module = importlib.util.module_from_spec(spec)
                loader.exec_module(module)
            except ImportError:
                module = None
        _modules[key] = None if module is None else (module, record["exports"])
    return _modules[key]


def kernel(name: str, args: tuple) -> Any | None:
    """The ahead-of-time compiled function for the kernel ``name`` (a key of
    :data:`KERNELS`) and these arguments' types, or None (numba's kernel must run): not
    enabled, not built, built from other sources or for another machine, or not for these
    types."""
    if not enabled():
        return None
    found = _load(directory())
    if found is None:
        return None
    module, exports = found
    import numba

    export = exports.get(_signature_key((name, *(numba.typeof(a) for a in args))))
    return None if export is None else getattr(module, export, None)


def main(argv: list[str] | None = None) -> int:
    from evoimrl.errors import OneLineParser

    p = OneLineParser(prog="python -m evoimrl.lifetime.aot",
                                description="Build the lifetime kernels ahead of time from "
                                "numba's cache (python -m evoimrl.lifetime.warm does it after "
                                "compiling), or say whether the built module is used.")
    p.add_argument("--status", action="store_true",
                   help="only say whether the module would be used here, and why not")
    args = p.parse_args(argv)
    if args.status:
        print(status())
        return 0
    return 0 if build() is not None else 1


if __name__ == "__main__":
    sys.exit(main())

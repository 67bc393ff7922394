"""The simulator's compiled functions: CasADi code generation, the system C compiler, a disk cache.

``chunk_functions(K, backend)`` returns a :class:`Simulator`: CasADi functions that advance ``z``
by ``K`` hybrid steps, ``fold`` (the final state only) and ``accum`` (every step's state, for
trajectories), and ``outputs`` (the per-sample outputs of a state, for trajectories). With the
``compiled`` backend the generated C is compiled once with the system compiler (``$CC``, else
``cc``/``gcc``) to a shared library in :func:`cache_dir`, keyed by a hash of the C source and
the compiler options.

The cache: a library is written under a temporary name and renamed into place (``os.replace``),
with the sha256 of its bytes beside it (``<name>.so.sha256``); a library whose digest does not
match, or that does not load, is rebuilt. Where no compiler is found, it fails, or the cache
cannot be used (read-only, no home directory), ``auto`` falls back to CasADi's virtual machine
with a warning and ``compiled`` raises ``RuntimeError``.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path
from typing import NamedTuple, TypeVar

import casadi as ca
import numpy as np

from sebic.model.hybrid_step import build_step
from sebic.model.trajectory import output_function

BACKENDS = ("auto", "compiled", "vm")
T = TypeVar("T")
CFLAGS = ("-O3", "-fPIC", "-shared", "-fno-math-errno")
#: For the stride's forward-mode derivative (:mod:`sebic.model.sensitivity`): its C source is 4.6 MB,
#: which ``-O1`` compiles in about a minute (``-O3`` takes several) to code about 9x faster than
#: CasADi's virtual machine, with the same numbers to the bit.
DERIVATIVE_CFLAGS = ("-O1", "-fPIC", "-shared", "-fno-math-errno")


class Simulator(NamedTuple):
    """The simulator's functions for one chunk length ``K``.

    ``fold(z (NZ,), theta (6,), P (NP,)) -> z (NZ,)`` after ``K`` steps; ``accum`` the same
    ``-> (NZ, K)`` every step's state; ``outputs(z, theta, P) -> (N_OUTPUTS,)`` (see
    :func:`sebic.model.trajectory.output_function`).
    """

    fold: ca.Function
    accum: ca.Function
    outputs: ca.Function


def evaluate(fn: ca.Function, *args: np.ndarray) -> list[np.ndarray]:
    """``fn(*args)`` on numpy arrays through CasADi's ``FunctionBuffer``: the same numbers as a plain
    call without its slow numpy/DM conversions. ``args[i]`` has the shape of input ``i`` (or its
    size); returns the outputs as (rows, cols) arrays."""
    dense = all(fn.sparsity_in(i).is_dense() for i in range(fn.n_in()))
    if not dense or not all(fn.sparsity_out(i).is_dense() for i in range(fn.n_out())):
        return [np.asarray(r) for r in fn.call(list(args))]
    buf, run = fn.buffer()
    held = []  # the buffers must outlive the call
    for i, a in enumerate(args):
        rows, cols = fn.size_in(i)
        col_major = np.asfortranarray(np.asarray(a, dtype=float).reshape(rows, cols, order="F")).T
        held.append(col_major)
        buf.set_arg(i, memoryview(col_major))
    outs = [np.empty(fn.size_out(i)[::-1]) for i in range(fn.n_out())]
    for i, out in enumerate(outs):
        buf.set_res(i, memoryview(out))
    run()
    return [out.T for out in outs]


def cache_dir() -> Path:
    """Where compiled libraries are kept: ``$SEBIC_CACHE_DIR`` (alias ``$SEBIC_CACHE``), else
    ``$XDG_CACHE_HOME/sebic``, else ``~/.cache/sebic``. Raises ``OSError`` without a home directory."""
    for var in ("SEBIC_CACHE_DIR", "SEBIC_CACHE"):
        if os.environ.get(var):
            return Path(os.environ[var])
    xdg = os.environ.get("XDG_CACHE_HOME")
    if xdg and os.path.isabs(xdg):  # the XDG spec ignores relative paths
        return Path(xdg) / "sebic"
    try:
        return Path.home() / ".cache" / "sebic"
    except (RuntimeError, KeyError) as exc:
        raise OSError(f"no home directory for the cache ({exc}); set SEBIC_CACHE_DIR") from exc


def find_compiler() -> str | None:
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


@lru_cache(maxsize=8)
def vm_functions(chunk: int) -> Simulator:
    """The :class:`Simulator` of ``chunk`` steps on CasADi's virtual machine (differentiable)."""
    step = build_step()
    z, theta, params = step.mx_in()
    args = [z, ca.repmat(theta, 1, chunk), ca.repmat(params, 1, chunk)]
    names = (["z", "theta", "P"], ["z_next"])
    fold = ca.Function(f"fold{chunk}", [z, theta, params], [step.fold(chunk)(*args)], *names)
    accum = ca.Function(f"accum{chunk}", [z, theta, params], [step.mapaccum(chunk)(*args)], *names)
    return Simulator(fold, accum, output_function())


def _source(functions: list[ca.Function], name: str) -> str:
    gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
    for f in functions:
        gen.add(f)
    with tempfile.TemporaryDirectory() as tmp:
        cwd = os.getcwd()
        try:
            os.chdir(tmp)
            gen.generate()
            return Path(tmp, f"{name}.c").read_text()
        finally:
            os.chdir(cwd)


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _digest_path(lib: Path) -> Path:
    return lib.with_name(lib.name + ".sha256")


def _is_valid(lib: Path) -> bool:
    """The library exists and its bytes match the digest written beside it."""
    try:
        return lib.is_file() and _digest_path(lib).read_text().strip() == _sha256(lib)
    except OSError:
        return False


def _build(source: str, compiler: str, lib: Path, flags: tuple[str, ...] = CFLAGS) -> None:
    """Compile ``source`` to ``lib`` atomically (temporary names in the cache, then ``os.replace``)."""
    lib.parent.mkdir(parents=True, exist_ok=True)
    build = Path(tempfile.mkdtemp(prefix=".build-", dir=lib.parent))
    try:
        (build / "src.c").write_text(source)
        cmd = [compiler, *flags, "src.c", "-o", "out.so", "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True, cwd=build)  # relative names: reproducible
        if proc.returncode != 0:
            raise RuntimeError(f"C compilation failed: {proc.stderr.strip()[:2000]}")
        (build / "out.sha256").write_text(_sha256(build / "out.so"))
        os.replace(build / "out.so", lib)
        os.replace(build / "out.sha256", _digest_path(lib))
    finally:
        shutil.rmtree(build, ignore_errors=True)


def load_compiled(functions: list[ca.Function], name: str, flags: tuple[str, ...] = CFLAGS) -> list[ca.Function]:
    """``functions`` compiled (with ``flags``) to one cached library ``<name>_<hash>.so`` and loaded
    (``ca.external``).

    Reuses a cached library whose digest matches; otherwise, or when it fails to load, (re)builds
    it. Raises ``RuntimeError`` (no compiler, compilation failed) or ``OSError`` (cache unusable).
    """
    compiler = find_compiler()
    if compiler is None:
        raise RuntimeError("no C compiler found (set CC, or install cc/gcc)")
    source = _source(functions, name)
    key = hashlib.sha256((source + " ".join(flags) + compiler + ca.__version__).encode()).hexdigest()[:20]
    lib = cache_dir() / f"{name}_{key}.so"
    if not _is_valid(lib):
        _build(source, compiler, lib, flags)
    try:
        return [ca.external(f.name(), str(lib)) for f in functions]
    except RuntimeError:  # it does not load (a bad file with a matching digest): build it again
        _build(source, compiler, lib, flags)
        return [ca.external(f.name(), str(lib)) for f in functions]


@lru_cache(maxsize=8)
def _compiled_functions(chunk: int) -> Simulator:
    return Simulator(*load_compiled(list(vm_functions(chunk)), f"sebic_chunk{chunk}"))


def chunk_functions(chunk: int, backend: str = "auto") -> Simulator:
    """The :class:`Simulator` of ``chunk`` steps on ``backend`` (see the module docstring)."""
    return on_backend(f"sebic_chunk{chunk}", lambda: _compiled_functions(chunk), lambda: vm_functions(chunk), backend)


#: Libraries that failed to build in this process, with the reason (``auto`` does not retry them).
_FAILED: dict[str, str] = {}


def on_backend(name: str, compiled: Callable[[], T], vm: Callable[[], T], backend: str) -> T:
    """``vm()`` on ``"vm"``; ``compiled()`` on ``"compiled"`` (``RuntimeError`` if library ``name``
    cannot be built or loaded); on ``"auto"`` ``compiled()`` where it can be, else ``vm()`` with a
    warning (once per process and library)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {list(BACKENDS)}, got {backend!r}")
    if backend == "vm" or (backend == "auto" and name in _FAILED):
        return vm()
    try:
        return compiled()
    except (RuntimeError, OSError) as exc:
        if backend == "compiled":
            if isinstance(exc, RuntimeError):
                raise
            raise RuntimeError(f"sebic: the compiled-code cache cannot be used ({exc}); set SEBIC_CACHE_DIR") from exc
        _FAILED[name] = str(exc)
        warnings.warn(f"sebic: falling back to CasADi's virtual machine ({exc})", RuntimeWarning, stacklevel=3)
        return vm()

"""The simulator's compiled functions: CasADi code generation, the system C compiler, a disk cache.

``chunk_functions(K, backend)`` returns CasADi functions that advance ``z`` by ``K`` hybrid steps:
``fold`` (the final state only) and ``accum`` (every step's state, for trajectories). With the
``compiled`` backend the generated C is compiled once with the system compiler (``$CC``, else
``cc``/``gcc``) to a shared library cached under ``$SEBIC_CACHE`` (default
``~/.cache/sebic``), keyed by a hash of the C source and the compiler options. Where no compiler
is found, or it fails, ``auto`` falls back to CasADi's virtual machine with a warning.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from functools import lru_cache
from pathlib import Path

import casadi as ca

from sebic.model.hybrid_step import build_step

BACKENDS = ("auto", "compiled", "vm")
CFLAGS = ("-O3", "-fPIC", "-shared", "-fno-math-errno")


def cache_dir() -> Path:
    root = os.environ.get("SEBIC_CACHE")
    return Path(root) if root else Path.home() / ".cache" / "sebic"


def find_compiler() -> str | None:
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


@lru_cache(maxsize=8)
def vm_functions(chunk: int) -> tuple[ca.Function, ca.Function]:
    """``(fold, accum)`` of ``chunk`` steps on CasADi's virtual machine (MX; differentiable)."""
    step = build_step()
    z, theta, params = step.mx_in()
    args = [z, ca.repmat(theta, 1, chunk), ca.repmat(params, 1, chunk)]
    names = (["z", "theta", "P"], ["z_next"])
    fold = ca.Function(f"fold{chunk}", [z, theta, params], [step.fold(chunk)(*args)], *names)
    accum = ca.Function(f"accum{chunk}", [z, theta, params], [step.mapaccum(chunk)(*args)], *names)
    return fold, accum


def _compile(functions: list[ca.Function], name: str) -> Path:
    compiler = find_compiler()
    if compiler is None:
        raise RuntimeError("no C compiler found (set CC, or install cc/gcc)")
    gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
    for f in functions:
        gen.add(f)
    with tempfile.TemporaryDirectory() as tmp:
        cwd = os.getcwd()
        try:
            os.chdir(tmp)
            gen.generate()
            source = Path(tmp, f"{name}.c").read_text()
        finally:
            os.chdir(cwd)
    key = hashlib.sha256((source + " ".join(CFLAGS) + compiler + ca.__version__).encode()).hexdigest()[:20]
    target = cache_dir() / f"{name}_{key}.so"
    if target.exists():
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp, f"{name}.c")
        src.write_text(source)
        out = Path(tmp, target.name)
        proc = subprocess.run([compiler, *CFLAGS, str(src), "-o", str(out), "-lm"], capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(f"C compilation failed: {proc.stderr.strip()[:2000]}")
        shutil.move(str(out), target)  # atomic within the cache's file system is not guaranteed; fine
    return target


@lru_cache(maxsize=8)
def _compiled_functions(chunk: int) -> tuple[ca.Function, ca.Function]:
    fold, accum = vm_functions(chunk)
    name = f"sebic_chunk{chunk}"
    lib = _compile([fold, accum], name)
    return ca.external(fold.name(), str(lib)), ca.external(accum.name(), str(lib))


def chunk_functions(chunk: int, backend: str = "auto") -> tuple[ca.Function, ca.Function]:
    """``(fold, accum)`` advancing ``z`` by ``chunk`` steps: ``(z, theta, P) -> z`` / ``-> Z (NZ, chunk)``."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {list(BACKENDS)}, got {backend!r}")
    if backend == "vm":
        return vm_functions(chunk)
    try:
        return _compiled_functions(chunk)
    except RuntimeError as exc:
        if backend == "compiled":
            raise
        warnings.warn(f"sebic: falling back to CasADi's virtual machine ({exc})", RuntimeWarning, stacklevel=2)
        return vm_functions(chunk)

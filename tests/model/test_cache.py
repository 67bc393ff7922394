"""The compiled-code cache: where it lives, what it trusts, and the VM fallback when it is unusable."""

from __future__ import annotations

import warnings
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from sebic.model import Leg, Status
from sebic.model import compiled as compiled_mod

needs_compiler = pytest.mark.skipif(compiled_mod.find_compiler() is None, reason="no C compiler")
CACHE_VARS = ("SEBIC_CACHE_DIR", "SEBIC_CACHE", "XDG_CACHE_HOME")


@pytest.fixture
def fresh(monkeypatch: pytest.MonkeyPatch):
    """No cache variables set, and no compiled simulator reused from earlier tests."""
    for var in CACHE_VARS:
        monkeypatch.delenv(var, raising=False)
    compiled_mod._compiled_functions.cache_clear()
    failed = dict(compiled_mod._FAILED)
    compiled_mod._FAILED.clear()
    yield monkeypatch
    compiled_mod._compiled_functions.cache_clear()
    compiled_mod._FAILED.clear()
    compiled_mod._FAILED.update(failed)


def _tiny(tag: str) -> ca.Function:
    x = ca.SX.sym("x", 3)
    return ca.Function(f"tiny_{tag}", [x], [ca.sin(x) * x[0] + 1.0])


def test_cache_dir_honours_the_overrides_and_xdg(fresh: pytest.MonkeyPatch, tmp_path: Path) -> None:
    fresh.setenv("HOME", str(tmp_path / "home"))
    assert compiled_mod.cache_dir() == tmp_path / "home" / ".cache" / "sebic"
    fresh.setenv("XDG_CACHE_HOME", "relative/ignored")
    assert compiled_mod.cache_dir() == tmp_path / "home" / ".cache" / "sebic"
    fresh.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert compiled_mod.cache_dir() == tmp_path / "xdg" / "sebic"
    fresh.setenv("SEBIC_CACHE", str(tmp_path / "alias"))
    assert compiled_mod.cache_dir() == tmp_path / "alias"
    fresh.setenv("SEBIC_CACHE_DIR", str(tmp_path / "override"))
    assert compiled_mod.cache_dir() == tmp_path / "override"


@needs_compiler
def test_library_is_written_atomically_with_its_digest(fresh: pytest.MonkeyPatch, tmp_path: Path) -> None:
    fresh.setenv("XDG_CACHE_HOME", str(tmp_path))
    f = _tiny("digest")
    (g,) = compiled_mod.load_compiled([f], "tiny_digest")
    np.testing.assert_array_equal(np.asarray(g([0.1, 0.2, 0.3])), np.asarray(f([0.1, 0.2, 0.3])))
    files = sorted(p.name for p in (tmp_path / "sebic").iterdir())
    assert len(files) == 2 and files[0].endswith(".so") and files[1] == files[0] + ".sha256", files


@needs_compiler
def test_corrupted_library_is_detected_and_rebuilt(fresh: pytest.MonkeyPatch, tmp_path: Path) -> None:
    fresh.setenv("SEBIC_CACHE_DIR", str(tmp_path))
    f = _tiny("corrupt")
    compiled_mod.load_compiled([f], "tiny_corrupt")
    (lib,) = tmp_path.glob("*.so")
    good = lib.read_bytes()
    lib.unlink()  # a new file, not the bytes of the one this process has loaded
    lib.write_bytes(b"garbage" * 100)
    (g,) = compiled_mod.load_compiled([f], "tiny_corrupt")
    assert lib.read_bytes()[:4] == b"\x7fELF" and len(lib.read_bytes()) == len(good)
    np.testing.assert_array_equal(np.asarray(g([0.4, 0.5, 0.6])), np.asarray(f([0.4, 0.5, 0.6])))


@needs_compiler
def test_unloadable_library_with_a_matching_digest_is_rebuilt(fresh: pytest.MonkeyPatch, tmp_path: Path) -> None:
    f = _tiny("unloadable")
    fresh.setenv("SEBIC_CACHE_DIR", str(tmp_path / "a"))
    compiled_mod.load_compiled([f], "tiny_unloadable")
    (lib,) = (tmp_path / "a").glob("*.so")
    other = tmp_path / "b"  # a path this process never loaded
    other.mkdir()
    bad = other / lib.name
    bad.write_bytes(b"not a library")
    (other / (lib.name + ".sha256")).write_text(compiled_mod._sha256(bad))
    fresh.setenv("SEBIC_CACHE_DIR", str(other))
    (g,) = compiled_mod.load_compiled([f], "tiny_unloadable")
    assert bad.read_bytes()[:4] == b"\x7fELF"
    np.testing.assert_array_equal(np.asarray(g([1.0, 2.0, 3.0])), np.asarray(f([1.0, 2.0, 3.0])))


@needs_compiler
def test_corrupted_simulator_library_is_rebuilt_same_results(fresh: pytest.MonkeyPatch, tmp_path: Path) -> None:
    fresh.setenv("SEBIC_CACHE_DIR", str(tmp_path))
    leg = Leg(backend="compiled")
    x0 = leg.full_state(np.array([-1.32, -0.35, 0.0, 0.0, 1.0, -0.5]))
    before = leg.rollout(x0, 0.2)
    (lib,) = tmp_path.glob("sebic_chunk*.so")
    lib.unlink()
    lib.write_bytes(b"\0" * 64)
    compiled_mod._compiled_functions.cache_clear()
    after = leg.rollout(x0, 0.2)
    assert compiled_mod._is_valid(lib)
    np.testing.assert_array_equal(before.x, after.x)
    np.testing.assert_array_equal(before.trajectory.ground, after.trajectory.ground)


def test_unusable_cache_falls_back_to_the_vm_with_a_warning(fresh: pytest.MonkeyPatch, tmp_path: Path) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    fresh.setenv("SEBIC_CACHE_DIR", str(blocker / "sub"))  # cannot be created, even as root
    s0 = np.array([-1.32, -0.35, 0.0, 0.0, 1.0, -0.5])
    theta = np.array([100.0, 900.0, 150.0, 150.0, 0.05, 0.05])
    with pytest.warns(RuntimeWarning, match="virtual machine"):
        r = Leg(backend="auto").stride(s0, theta)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ref = Leg(backend="vm").stride(s0, theta)
    assert r.status == ref.status == Status.OK
    np.testing.assert_array_equal(r.state, ref.state)
    with pytest.raises(RuntimeError, match="cache"):
        Leg(backend="compiled").stride(s0, theta)


def test_no_home_directory_falls_back_to_the_vm(fresh: pytest.MonkeyPatch) -> None:
    def no_home() -> Path:
        raise RuntimeError("Could not determine home directory.")

    fresh.setattr(Path, "home", staticmethod(no_home))
    with pytest.raises(OSError, match="SEBIC_CACHE_DIR"):
        compiled_mod.cache_dir()
    with pytest.warns(RuntimeWarning, match="virtual machine"):
        compiled_mod.chunk_functions(256, "auto")

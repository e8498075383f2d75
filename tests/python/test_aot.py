"""The SCP's traced programs kept on disk (riskplan.refine.aot): written owner-only once per signature, read back
by a new instance (a new process holds nothing else), equal results, the one switch, and a damaged file exported
again."""

import os
import stat

import numpy as np
import pytest

from riskplan.jax_config import jax
from riskplan.refine.aot import FOLDER, ExportedFunction

jnp = jax.numpy


def _fn(a, b, scale: float = 1.0):
    return {"s": scale * jnp.sin(a) @ b, "n": jnp.sum(a * a)}


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("JAX_COMPILATION_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("RISKPLAN_JAX_CACHE", "1")
    return tmp_path / "cache" / FOLDER


def _args(n=3):
    rng = np.random.default_rng(0)
    return rng.normal(size=(n, n)), rng.normal(size=(n,))


def test_exported_once_per_signature_then_read_back(cache):
    a, b = _args()
    first = ExportedFunction("f", _fn, key="k1")
    out = first(a, b, scale=2.0)
    first(a, b, scale=2.0)
    assert (first.exported, first.loaded) == (1, 0)
    files = sorted(cache.iterdir())
    assert len(files) == 1 and stat.S_IMODE(os.stat(files[0]).st_mode) == 0o600
    assert stat.S_IMODE(os.stat(cache.parent).st_mode) == 0o700

    second = ExportedFunction("f", _fn, key="k1")  # what a new process has: nothing in memory
    again = second(a, b, scale=2.0)
    assert (second.exported, second.loaded) == (0, 1)
    np.testing.assert_allclose(again["s"], out["s"], rtol=0, atol=1e-14)
    np.testing.assert_allclose(again["s"], 2.0 * np.sin(a) @ b, rtol=1e-12)

    # a new shape, a new static value or a new key is a new signature: traced and written, never a wrong program
    second(*_args(4), scale=2.0)
    second(a, b, scale=3.0)
    ExportedFunction("f", _fn, key="k2")(a, b, scale=2.0)
    assert second.exported == 2 and len(list(cache.iterdir())) == 4
    np.testing.assert_allclose(second(a, b, scale=3.0)["s"], 3.0 * np.sin(a) @ b, rtol=1e-12)


def test_a_damaged_file_is_exported_again(cache):
    a, b = _args()
    ExportedFunction("f", _fn, key="k")(a, b)
    (path,) = cache.iterdir()
    path.write_bytes(b"not a program")
    fresh = ExportedFunction("f", _fn, key="k")
    np.testing.assert_allclose(fresh(a, b)["n"], np.sum(a * a), rtol=1e-12)
    assert (fresh.exported, fresh.loaded) == (1, 0)
    assert ExportedFunction("f", _fn, key="k")(a, b) is not None and path.read_bytes() != b"not a program"


def test_the_cache_switch_turns_the_files_off(tmp_path, monkeypatch):
    monkeypatch.setenv("JAX_COMPILATION_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("RISKPLAN_JAX_CACHE", "0")
    a, b = _args()
    f = ExportedFunction("f", _fn, key="k")
    np.testing.assert_allclose(f(a, b)["n"], np.sum(a * a), rtol=1e-12)
    assert (f.exported, f.loaded) == (0, 0) and not (tmp_path / "cache").exists()


def test_another_riskplan_source_is_another_program(cache, monkeypatch):
    """A program exported by another version of riskplan's code is never read back as this one's."""
    import riskplan.refine.aot as aot

    a, b = _args()
    ExportedFunction("f", _fn, key="k")(a, b)
    monkeypatch.setattr(aot, "source_digest", lambda: "another riskplan")
    again = ExportedFunction("f", _fn, key="k")
    again(a, b)
    assert (again.exported, again.loaded) == (1, 0) and len(list(cache.iterdir())) == 2

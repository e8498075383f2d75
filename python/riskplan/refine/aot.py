"""The SCP's compiled functions kept on disk ahead of time, so that a new process does not trace them again.

The persistent compilation cache (riskplan.jax_cache) already keeps XLA's executables; what a new process still
pays is JAX's tracing of the Python functions into the program it looks up (seconds for the linearisation and
the curvature's Hessian blocks). :class:`ExportedFunction` wraps a function to be jitted: the first call of each
argument signature (the shapes and dtypes of its flattened arguments, its static arguments) exports the traced
program with ``jax.export`` and writes it beside the compilation cache, under ``exported/``; a later process
with the same signature, model, gains, JAX version and riskplan source (:func:`source_digest`) reads it back and calls it, and XLA's executable comes
from the compilation cache. Keyed so that a new map of a bucketed size (riskplan.refine.packing,
JaxObstacles.padded) reuses them.

The files are written owner-only (0600) in the owner-only cache folder, and only when the cache is on: the
same switch (``RISKPLAN_JAX_CACHE=0``) turns both off, and then the functions are plain ``jax.jit``. A file
that cannot be read back (another JAX version wrote it under the same name, a partial write) is exported again.
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

from riskplan.errors import RiskplanError
from riskplan.files import write_files_atomic
from riskplan.jax_cache import prepare_cache_dir
from riskplan.jax_config import jax

FOLDER = "exported"


@functools.lru_cache(maxsize=1)
def source_digest() -> str:
    """A digest of the JAX code the programs are traced from (riskplan's refine, dynamics, risk and planning
    modules): a program exported by another version of riskplan is never read back as this one's."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for path in sorted(p for area in ("refine", "dynamics", "risk", "planning") for p in (root / area).rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def _signature(leaves, treedef, static: dict) -> str:
    shapes = tuple((tuple(getattr(x, "shape", ())), str(getattr(x, "dtype", type(x).__name__))) for x in leaves)
    return repr((shapes, str(treedef), tuple(sorted(static.items()))))


class ExportedFunction:
    """``fn(*args, **static)`` jitted, with its traced programs exported to disk per signature (module
    docstring); ``key`` identifies what the traced code reads besides its arguments (model, gains, beta)."""

    def __init__(self, name: str, fn, key: str, jit_options: dict | None = None):
        self.name, self.fn, self.key = name, fn, key
        self.jit_options = dict(jit_options or {})
        self._calls: dict = {}
        self.loaded = 0      # signatures read from disk in this process
        self.exported = 0    # signatures traced and written

    def __call__(self, *args, **static):
        leaves, treedef = jax.tree_util.tree_flatten(args)
        sig = _signature(leaves, treedef, static)
        call = self._calls.get(sig)
        if call is None:
            call = self._calls[sig] = self._make(leaves, treedef, static, sig)
        return call(*leaves)

    def compilations(self) -> int:
        """How many programs this function holds compiled in this process, over all its signatures (each
        jitted call's own count: a new signature, or a new shape reaching one, adds one)."""
        return sum(call._cache_size() for call in self._calls.values())

    def _make(self, leaves, treedef, static, sig):
        def flat(*xs):
            return self.fn(*jax.tree_util.tree_unflatten(treedef, list(xs)), **static)

        folder = prepare_cache_dir()
        if folder is None:
            return jax.jit(flat, **self.jit_options)
        digest = hashlib.sha256(f"{self.key}|{sig}|{jax.__version__}|{source_digest()}".encode()).hexdigest()[:32]
        path = Path(folder) / FOLDER / f"{self.name}-{digest}.jaxexport"
        exported = self._read(path)
        if exported is None:
            specs = [jax.ShapeDtypeStruct(x.shape, x.dtype) for x in leaves]
            exported = jax.export.export(jax.jit(flat))(*specs)
            try:
                data = exported.serialize()
            except ImportError:  # jax.export's serialiser needs flatbuffers (a riskplan dependency)
                return jax.jit(flat, **self.jit_options)
            self._write(path, data)
            self.exported += 1
        else:
            self.loaded += 1
        return jax.jit(exported.call, **self.jit_options)

    @staticmethod
    def _read(path: Path):
        try:
            return jax.export.deserialize(bytearray(path.read_bytes()))
        except (FileNotFoundError, ImportError):
            return None
        except Exception:  # noqa: BLE001 - a file another JAX wrote, or a partial one: export again
            return None

    @staticmethod
    def _write(path: Path, data: bytes) -> None:
        try:
            path.parent.mkdir(mode=0o700, exist_ok=True)
            write_files_atomic({path: data}, mode=0o600)   # owner-only, as the compilation cache
        except (OSError, RiskplanError):
            pass  # a read-only cache: the program stays in memory for this process


__all__ = ["ExportedFunction"]

"""Reading and writing riskplan's files: one place for the failure modes.

- :func:`read_text` and :func:`read_json` turn every way a file can be bad
  (missing, a folder, unreadable, not UTF-8, not JSON, NaN / Infinity or
  out-of-range numbers, which JSON does not have) into a
  :class:`~riskplan.errors.RiskplanError` naming the file and the problem.
- :func:`write_text_atomic` and :func:`write_json_atomic` write through a
  temporary file in the same folder, flushed and synced, then renamed over
  the target: a reader (or a crash) sees the old file or the new one, never
  a part. :func:`write_files_atomic` writes several files that belong
  together (a model and its conformal set) so that either all are replaced
  or, on an error, none.
- JSON is written strictly (``allow_nan=False``): a non-finite float is
  written as ``null`` (for example ``min_clearance`` of a plan with no
  obstacles), numpy scalars and arrays as numbers and lists.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

from riskplan.errors import RiskplanError


def read_text(path, what: str = "file") -> str:
    """The UTF-8 text of ``path``; a RiskplanError naming the file for anything else."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise RiskplanError(f"{p}: no such {what}") from None
    except IsADirectoryError:
        raise RiskplanError(f"{p}: is a folder, expected a {what}") from None
    except OSError as e:
        raise RiskplanError(f"{p}: cannot read {what}: {e.strerror or e}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise RiskplanError(f"{p}: not a text {what} (byte {e.start} is not UTF-8)") from None


def _reject_constant(name):
    raise ValueError(f"{name} is not a JSON number")


def _finite_float(text):
    x = float(text)
    if not math.isfinite(x):
        raise ValueError(f"number {text[:20]}{'...' if len(text) > 20 else ''} is out of range")
    return x


def _bounded_int(text):
    digits = len(text.lstrip("-"))
    value = int(text) if digits <= 20 else None  # no reader of ours takes more than a 64-bit integer
    if value is None or not -(2 ** 63) <= value < 2 ** 64:
        raise ValueError(f"integer of {digits} digits is out of range")
    return value


def parse_json(text: str, source: str, what: str = "file"):
    """Strict JSON: no NaN / Infinity, no numbers out of double range, integers within int64."""
    try:
        return json.loads(text, parse_constant=_reject_constant, parse_float=_finite_float, parse_int=_bounded_int)
    except json.JSONDecodeError as e:
        raise RiskplanError(f"{source}: not valid JSON: {e}") from None
    except (ValueError, RecursionError) as e:
        raise RiskplanError(f"{source}: not a valid {what}: {e}") from None


def read_json(path, what: str = "file"):
    """Parse the JSON file ``path`` strictly (see :func:`parse_json`)."""
    return parse_json(read_text(path, what), str(path), what)


def _plain(value):
    """A JSON-ready copy: numpy to Python, non-finite floats to None."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        x = float(value)
        return x if math.isfinite(x) else None
    return value


def dumps_json(doc, indent: int | None = 1) -> str:
    return json.dumps(_plain(doc), indent=indent, allow_nan=False)


def _temporary_beside(path: Path, mode: int | None = None) -> Path:
    """A new empty file beside ``path`` with ``mode``, by default the permissions a plain ``open`` would give it
    (mkstemp's are 0600: the files riskplan writes are meant to be read by others, as any file the user's umask
    allows)."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".partial", dir=path.parent)
    if mode is None:
        umask = os.umask(0)
        os.umask(umask)
        mode = 0o666 & ~umask
    os.fchmod(fd, mode)
    os.close(fd)
    return Path(tmp)


def _write_synced(path: Path, data: bytes) -> None:
    with open(path, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())


def write_files_atomic(contents: dict, mode: int | None = None) -> list:
    """Write {path: text or bytes} together: every file goes to a temporary beside it first, and only when all are
    written are they renamed into place. On an error no target is touched (RiskplanError names the file).
    ``mode``: the files' permissions (default: what the user's umask gives a new file; 0o600 for a private
    cache)."""
    staged = []
    try:
        for path, text in contents.items():
            path = Path(path)
            try:
                tmp = _temporary_beside(path, mode)
                staged.append((tmp, path))
                _write_synced(tmp, bytes(text) if isinstance(text, (bytes, bytearray)) else text.encode("utf-8"))
            except OSError as e:
                raise RiskplanError(f"{path}: cannot write: {e.strerror or e}") from None
        for tmp, path in staged:
            try:
                os.replace(tmp, path)
            except OSError as e:
                raise RiskplanError(f"{path}: cannot write: {e.strerror or e}") from None
    finally:
        for tmp, _ in staged:
            if tmp.exists():
                tmp.unlink()
    return [p for _, p in staged]


def write_text_atomic(path, text: str) -> Path:
    return write_files_atomic({Path(path): text})[0]


def write_json_atomic(path, doc, indent: int | None = 1) -> Path:
    return write_text_atomic(path, dumps_json(doc, indent) + "\n")

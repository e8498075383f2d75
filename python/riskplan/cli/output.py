"""Output paths for commands that write files: clear errors, no traceback."""

from __future__ import annotations

import os
from pathlib import Path

from riskplan.errors import RiskplanError


def writable_file(path, what: str = "--out") -> Path:
    """`path` as a Path whose folder exists (created if missing) and is writable."""
    p = Path(path)
    folder = p.parent if str(p.parent) else Path(".")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise RiskplanError(f"{what} {p}: cannot create folder {folder}: {e.strerror}") from None
    if not os.access(folder, os.W_OK):
        raise RiskplanError(f"{what} {p}: folder {folder} is not writable")
    if p.is_dir():
        raise RiskplanError(f"{what} {p}: is a folder, expected a file name")
    return p

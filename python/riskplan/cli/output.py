"""Output paths for commands that write files: clear errors, no traceback."""

from __future__ import annotations

import os
from pathlib import Path

from riskplan.errors import RiskplanError


def writable_dir(folder, what: str = "--out", shown=None) -> Path:
    """`folder` as a Path that exists (created if missing) and is writable."""
    folder = Path(folder)
    shown = folder if shown is None else shown
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise RiskplanError(f"{what} {shown}: cannot create folder {folder}: {e.strerror}") from None
    if not os.access(folder, os.W_OK):
        raise RiskplanError(f"{what} {shown}: folder {folder} is not writable")
    return folder


def writable_file(path, what: str = "--out") -> Path:
    """`path` as a Path whose folder exists (created if missing) and is writable."""
    p = Path(path)
    writable_dir(p.parent if str(p.parent) else Path("."), what, shown=p)
    if p.is_dir():
        raise RiskplanError(f"{what} {p}: is a folder, expected a file name")
    return p

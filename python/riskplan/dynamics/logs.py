"""Rover logs: the CSV column format users bring real data in, and its checks.

Format: a header line, then one row per sample, comma separated, columns
(any order, extra columns ignored)::

    t       s      sample time, strictly increasing
    x, y    m      position
    theta   rad    heading
    v_x     m/s    forward velocity
    omega   rad/s  yaw rate
    v_cmd   m/s    commanded forward velocity (held until the next row)
    omega_cmd rad/s commanded yaw rate
"""

from __future__ import annotations

import io

from pathlib import Path

import numpy as np

from riskplan.errors import RiskplanError
from riskplan.files import read_text, write_text_atomic

COLUMNS = ("t", "x", "y", "theta", "v_x", "omega", "v_cmd", "omega_cmd")


class LogError(RiskplanError):
    """A log file that cannot be used."""


def write_log(path, columns: dict) -> Path:
    path = Path(path)
    data = np.stack([np.asarray(columns[c], dtype=float) for c in COLUMNS], axis=1)
    buffer = io.StringIO()
    np.savetxt(buffer, data, delimiter=",", header=",".join(COLUMNS), comments="", fmt="%.9g")
    return write_text_atomic(path, buffer.getvalue())


def read_log(path, min_rows: int = 2) -> dict:
    """Read and check a log; one clear message per problem."""
    path = Path(path)
    try:
        text = read_text(path, "log")
    except RiskplanError as e:
        raise LogError(str(e)) from None
    lines = text.splitlines()
    header = lines[0].strip() if lines else ""
    names = [h.strip() for h in header.split(",")]
    missing = [c for c in COLUMNS if c not in names]
    if missing:
        raise LogError(f"{path}: missing column(s) {', '.join(missing)} (header has: {', '.join(names)}; "
                       f"expected {', '.join(COLUMNS)})")
    try:
        data = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
    except ValueError as e:
        raise LogError(f"{path}: unreadable row: {e}") from None
    if data.shape[0] < min_rows:
        raise LogError(f"{path}: {data.shape[0]} rows; at least {min_rows} needed")
    if data.shape[1] != len(names):
        raise LogError(f"{path}: rows have {data.shape[1]} values but the header names {len(names)} columns")
    cols = {c: data[:, names.index(c)] for c in COLUMNS}
    for c in COLUMNS:
        bad = ~np.isfinite(cols[c])
        if bad.any():
            i = int(np.argmax(bad))
            raise LogError(f"{path}: column {c}: {int(bad.sum())} non-finite value(s) (NaN or inf), first at data row {i + 1}")
    dt = np.diff(cols["t"])
    if (dt <= 0).any():
        i = int(np.argmax(dt <= 0))
        raise LogError(f"{path}: column t: time is not strictly increasing at data row {i + 2} "
                       f"({cols['t'][i]:g} -> {cols['t'][i + 1]:g})")
    return cols

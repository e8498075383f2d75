"""Point clouds in and out: PLY (ASCII and binary, through plyfile), ``.npy``
and ``.xyz`` text, all N x 3 points in metres with z up.

Problems get one clear message (:class:`CloudError`): missing file, a PLY
without x, y, z vertex properties, a truncated or corrupt PLY, the wrong
number of columns, an empty cloud. Non-finite points (NaN, inf) are dropped
and counted, not fatal, unless nothing finite is left.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from riskplan.errors import RiskplanError


class CloudError(RiskplanError):
    """A point cloud that cannot be used."""


def read_cloud(path) -> tuple[np.ndarray, int]:
    """(points (N, 3) float64, number of non-finite points dropped)."""
    path = Path(path)
    if not path.exists():
        raise CloudError(f"{path}: no such file")
    suffix = path.suffix.lower()
    try:
        if suffix == ".ply":
            pts = _read_ply(path)
        elif suffix == ".npy":
            pts = np.load(path, allow_pickle=False)
        elif suffix in (".xyz", ".txt", ".csv"):
            pts = np.loadtxt(path, delimiter="," if suffix == ".csv" else None, ndmin=2, comments="#")
        else:
            raise CloudError(f"{path}: unknown cloud format '{suffix}' (expected .ply, .npy or .xyz)")
    except CloudError:
        raise
    except (ValueError, OSError, EOFError) as e:
        raise CloudError(f"{path}: cannot read point cloud: {e}") from None
    pts = np.asarray(pts, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise CloudError(f"{path}: expected N x 3 points (x, y, z in metres), got shape {pts.shape}")
    if len(pts) == 0:
        raise CloudError(f"{path}: the cloud is empty")
    finite = np.all(np.isfinite(pts), axis=1)
    dropped = int((~finite).sum())
    if dropped == len(pts):
        raise CloudError(f"{path}: all {len(pts)} points are non-finite (NaN or inf)")
    return pts[finite], dropped


def _read_ply(path: Path) -> np.ndarray:
    from plyfile import PlyData, PlyParseError

    try:
        ply = PlyData.read(str(path))
    except PlyParseError as e:
        raise CloudError(f"{path}: not a valid PLY file: {e}") from None
    except (ValueError, EOFError, IndexError) as e:
        raise CloudError(f"{path}: truncated or corrupt PLY: {e}") from None
    if "vertex" not in ply:
        raise CloudError(f"{path}: PLY has no 'vertex' element")
    v = ply["vertex"]
    names = v.data.dtype.names or ()
    missing = [c for c in ("x", "y", "z") if c not in names]
    if missing:
        raise CloudError(f"{path}: PLY vertices lack {', '.join(missing)} (have: {', '.join(names)})")
    return np.stack([np.asarray(v[c], dtype=float) for c in ("x", "y", "z")], axis=1)


def write_ply(path, points: np.ndarray, binary: bool = True) -> Path:
    from plyfile import PlyData, PlyElement

    pts = np.asarray(points, dtype=np.float32)
    data = np.empty(len(pts), dtype=[("x", "f4"), ("y", "f4"), ("z", "f4")])
    data["x"], data["y"], data["z"] = pts[:, 0], pts[:, 1], pts[:, 2]
    PlyData([PlyElement.describe(data, "vertex")], text=not binary).write(str(path))
    return Path(path)

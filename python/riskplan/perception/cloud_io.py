"""Point clouds in and out: PLY (ASCII and binary, through plyfile), PCD
(ASCII, binary and binary_compressed, through pypcd4: the ``riskplan[ros]``
extra), ``.npy`` and ``.xyz`` text, all N x 3 points in metres with z up.
ROS bags are read by :mod:`riskplan.ros.bag_clouds`.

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
        elif suffix == ".pcd":
            pts = _read_pcd(path)
        elif suffix == ".npy":
            pts = np.load(path, allow_pickle=False)
        elif suffix in (".xyz", ".txt", ".csv"):
            pts = np.loadtxt(path, delimiter="," if suffix == ".csv" else None, ndmin=2, comments="#")
        else:
            raise CloudError(f"{path}: unknown cloud format '{suffix}' (expected .ply, .pcd, .npy or .xyz; "
                             "ROS bags: .bag, .mcap, .db3 or a rosbag2 folder)")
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


def _pcd():
    try:
        import pypcd4
    except ImportError:
        raise CloudError("reading and writing .pcd needs pypcd4: pip install 'riskplan[ros]'") from None
    return pypcd4


def _read_pcd(path: Path) -> np.ndarray:
    pypcd4 = _pcd()
    try:
        pc = pypcd4.PointCloud.from_path(path)
    except CloudError:
        raise
    except Exception as e:  # noqa: BLE001 - pypcd4 raises many kinds on a bad header or body
        if hasattr(e, "errors"):  # pydantic's ValidationError of the header: name the entries
            bad = sorted({str(err["loc"][0]).upper() for err in e.errors() if err.get("loc")})
            raise CloudError(f"{path}: not a valid PCD file: header entries missing or bad: {', '.join(bad)}") from None
        first = str(e).splitlines()[0] if str(e) else ""
        raise CloudError(f"{path}: not a valid PCD file: {type(e).__name__}: {first}") from None
    missing = [c for c in ("x", "y", "z") if c not in pc.fields]
    if missing:
        raise CloudError(f"{path}: PCD points lack {', '.join(missing)} (have: {', '.join(pc.fields)})")
    return np.asarray(pc.numpy(("x", "y", "z")), dtype=float)


def write_pcd(path, points: np.ndarray, encoding: str = "binary") -> Path:
    """Write (N, 3) points (m) as PCD v0.7, float32 x y z; encoding "ascii", "binary" or "binary_compressed"."""
    pypcd4 = _pcd()
    encodings = {"ascii": pypcd4.Encoding.ASCII, "binary": pypcd4.Encoding.BINARY,
                 "binary_compressed": pypcd4.Encoding.BINARY_COMPRESSED}
    if encoding not in encodings:
        raise CloudError(f"PCD encoding: expected one of {', '.join(encodings)}, got {encoding!r}")
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float32))
    pypcd4.PointCloud.from_xyz_points(pts).save(str(path), encoding=encodings[encoding])
    return Path(path)


#: the PLY header comment that carries a capture's sensor origin (m): "comment riskplan origin X Y Z"
_ORIGIN_COMMENT = "riskplan origin"


def write_ply(path, points: np.ndarray, binary: bool = True, origins=None) -> Path:
    """Write (N, 3) points (m) as PLY, float32 x y z; ``origins`` (k, 3) m, the captures' sensor origins, go into
    the header as comments (:func:`read_cloud_origins` reads them back)."""
    from plyfile import PlyData, PlyElement

    pts = np.asarray(points, dtype=np.float32)
    data = np.empty(len(pts), dtype=[("x", "f4"), ("y", "f4"), ("z", "f4")])
    data["x"], data["y"], data["z"] = pts[:, 0], pts[:, 1], pts[:, 2]
    comments = [f"{_ORIGIN_COMMENT} {o[0]:.9g} {o[1]:.9g} {o[2]:.9g}"
                for o in np.asarray(origins, dtype=float).reshape(-1, 3)] if origins is not None else []
    PlyData([PlyElement.describe(data, "vertex")], text=not binary, comments=comments).write(str(path))
    return Path(path)


def read_cloud_origins(path) -> np.ndarray | None:
    """(k, 3) the sensor origins (m) a cloud file carries (a PLY written by :func:`write_ply` with origins), or None
    when it carries none."""
    path = Path(path)
    if path.suffix.lower() != ".ply" or not path.exists():
        return None
    comments = []
    with open(path, "rb") as fh:   # a PLY header is ASCII lines up to "end_header", in any encoding of the body
        for _ in range(10000):
            line = fh.readline()
            if not line or line.strip() == b"end_header":
                break
            if line.startswith(b"comment "):
                comments.append(line[len(b"comment "):].decode("ascii", "replace").strip())
    rows = []
    for c in comments:
        if c.startswith(_ORIGIN_COMMENT + " "):
            try:
                rows.append([float(v) for v in c[len(_ORIGIN_COMMENT):].split()])
            except ValueError:
                raise CloudError(f"{path}: bad sensor origin in the header: {c!r}") from None
    if not rows:
        return None
    if any(len(r) != 3 or not np.all(np.isfinite(r)) for r in rows):
        raise CloudError(f"{path}: a sensor origin in the header is not 3 finite numbers (x y z, m)")
    return np.array(rows)

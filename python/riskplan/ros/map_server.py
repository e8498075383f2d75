"""The RiskMap as a nav2 ``map_server`` map: a YAML file and an 8-bit PGM.

nav2's map_server (and ROS 1's) loads the pair as is. What a cell holds:

- the RiskMap (paper eq. 3) at the cell's centre, for the rover's *centre*:
  eq. 3 is written in the rover disc's clearance d_i = sdf_i - r, so the map
  is a configuration-space map, already grown by the rover radius r (give
  nav2 a point footprint, or no extra inflation, to use it as such);
- 1 where d < 0, i.e. where the rover disc would overlap an obstacle's
  nominal footprint. The RiskMap itself peaks at 1 on that boundary and
  falls back towards 0 deep inside an obstacle, a place no costmap may read
  as free; ``interior="risk"`` writes the bare RiskMap there too.

The encoding (``mode: scale``, ``negate: 0``): a pixel value x in 0..255
means an occupancy probability p = (255 - x) / 255; we write
x = round(255 (1 - c)) for the cell value c, so p = c within 1/510 (half a
grey level). map_server then loads cells with p > ``occupied_thresh``
(default 0.65, nav2's own default: within about 0.93 sigma of the boundary)
as occupied (100), cells with p < ``free_thresh`` (default 0.01: past about
3 sigma) as free (0), and grades the cells in between linearly from 0 to
100, so the costmap keeps each obstacle's sigma band as graded cost.
``resolution`` is the cell size (m); ``origin`` is the pose (x, y, yaw) of
the lower-left pixel's corner, the workspace's corner (0, 0, 0). The image's
first row is the top (largest y), as map_server expects.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from riskplan.errors import RiskplanError
from riskplan.files import write_files_atomic
from riskplan.risk.grid import cell_centres, risk_cells
from riskplan.scenario.model import Scenario


def pgm_bytes(image: np.ndarray, comment: str = "") -> bytes:
    """A binary (P5) 8-bit PGM of ``image`` (rows, cols) uint8, first row on top."""
    img = np.asarray(image, dtype=np.uint8)
    head = "P5\n" + "".join(f"# {line}\n" for line in comment.splitlines()) + f"{img.shape[1]} {img.shape[0]}\n255\n"
    return head.encode("ascii") + np.ascontiguousarray(img).tobytes()


def risk_image(risk: np.ndarray) -> np.ndarray:
    """PGM pixels of a RiskMap grid (ny, nx) with row 0 at the bottom: flipped to top-first, 255 (1 - r)."""
    return np.rint(255.0 * (1.0 - np.clip(risk, 0.0, 1.0)))[::-1].astype(np.uint8)


INTERIORS = ("occupied", "risk")


def map_cells(scenario: Scenario, resolution: float, interior: str = "occupied") -> np.ndarray:
    """Cell values (ny, nx) in [0, 1], row 0 at the bottom: the RiskMap at each centre, and with
    ``interior="occupied"`` 1 where the rover disc centred there overlaps a nominal obstacle."""
    if interior not in INTERIORS:
        raise RiskplanError(f"interior: expected one of {', '.join(INTERIORS)}, got {interior!r}")
    cells = risk_cells(scenario, resolution)
    if interior == "occupied" and scenario.obstacles:
        centres = cell_centres(scenario.workspace, resolution)
        inside = scenario.sdf(centres.reshape(-1, 2)).reshape(cells.shape) < 0.0
        cells = np.where(inside, 1.0, cells)
    return cells


def write_map_server(scenario: Scenario, yaml_path, resolution: float = 0.05, occupied_thresh: float = 0.65,
                     free_thresh: float = 0.01, interior: str = "occupied") -> tuple[Path, Path]:
    """Write ``yaml_path`` and the PGM beside it (same stem); (yaml path, pgm path)."""
    import yaml

    if not (math.isfinite(free_thresh) and math.isfinite(occupied_thresh) and 0 <= free_thresh < occupied_thresh <= 1):
        raise RiskplanError(f"map thresholds: need 0 <= free_thresh < occupied_thresh <= 1, "
                            f"got free {free_thresh!r}, occupied {occupied_thresh!r}")
    yaml_path = Path(yaml_path)
    if yaml_path.suffix.lower() not in (".yaml", ".yml"):
        raise RiskplanError(f"{yaml_path}: the map_server file must end in .yaml")
    pgm_path = yaml_path.with_suffix(".pgm")
    risk = map_cells(scenario, resolution, interior)
    doc = {
        "image": pgm_path.name,
        "mode": "scale",
        "resolution": float(resolution),
        "origin": [0.0, 0.0, 0.0],
        "negate": 0,
        "occupied_thresh": float(occupied_thresh),
        "free_thresh": float(free_thresh),
    }
    note = (f"riskplan RiskMap of scenario {scenario.name} for the rover centre (radius {scenario.robot_radius:g} m), "
            f"interior {interior}: pixel = round(255 (1 - value)), {risk.shape[1]} x {risk.shape[0]} cells of "
            f"{resolution:g} m")
    text = f"# {note}\n# loads with nav2_map_server as is (mode scale: occupancy = 1 - pixel / 255)\n"
    text += yaml.safe_dump(doc, sort_keys=False)
    write_files_atomic({yaml_path: text, pgm_path: pgm_bytes(risk_image(risk), note)})
    return yaml_path, pgm_path


def read_pgm(path) -> np.ndarray:
    """An 8-bit binary (P5) PGM as (rows, cols) uint8, first row on top (comments allowed)."""
    path = Path(path)
    data = path.read_bytes()
    tokens, pos = [], 0
    while len(tokens) < 4:
        while pos < len(data) and data[pos:pos + 1].isspace():
            pos += 1
        if data[pos:pos + 1] == b"#":
            pos = data.index(b"\n", pos) + 1
            continue
        end = pos
        while end < len(data) and not data[end:end + 1].isspace():
            end += 1
        tokens.append(data[pos:end].decode("ascii"))
        pos = end
    magic, w, h, maxval = tokens[0], int(tokens[1]), int(tokens[2]), int(tokens[3])
    if magic != "P5" or maxval != 255:
        raise RiskplanError(f"{path}: expected an 8-bit binary PGM (P5, maxval 255), got {magic} maxval {maxval}")
    body = data[pos + 1:]
    if len(body) != w * h:
        raise RiskplanError(f"{path}: {len(body)} pixel bytes for {w} x {h}")
    return np.frombuffer(body, dtype=np.uint8).reshape(h, w)

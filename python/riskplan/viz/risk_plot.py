"""The RiskMap of a scenario as a heat map with obstacles, their +-sigma
bands, start and goal."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from riskplan.scenario.model import CircleObstacle, Scenario  # noqa: E402


def risk_grid(scenario: Scenario, resolution: float = 0.02):
    """RiskMap sampled on a grid over the workspace: (xs (nx,), ys (ny,), risk (ny, nx))."""
    W, H = scenario.workspace
    xs = np.arange(0.0, W + 1e-9, resolution)
    ys = np.arange(0.0, H + 1e-9, resolution)
    X, Y = np.meshgrid(xs, ys)
    risk = scenario.risk_map(np.stack([X.ravel(), Y.ravel()], axis=1)).reshape(X.shape)
    return xs, ys, risk


def _outline(obstacle, offset: float, n: int = 200) -> np.ndarray:
    """Closed outline of the obstacle grown (offset > 0) or shrunk by `offset` (m), (n, 2)."""
    if isinstance(obstacle, CircleObstacle):
        r = max(obstacle.radius + offset, 0.0)
        t = np.linspace(0, 2 * np.pi, n)
        return obstacle.center + r * np.stack([np.cos(t), np.sin(t)], axis=1)
    v = np.asarray(obstacle.vertices)
    if offset >= 0:  # Minkowski sum with a disc: edges pushed out, arcs at vertices
        pts = []
        m = len(v)
        for i in range(m):
            a, b, c = v[i - 1], v[i], v[(i + 1) % m]
            n0 = np.array([b[1] - a[1], a[0] - b[0]]); n0 /= np.linalg.norm(n0)
            n1 = np.array([c[1] - b[1], b[0] - c[0]]); n1 /= np.linalg.norm(n1)
            t0, t1 = np.arctan2(n0[1], n0[0]), np.arctan2(n1[1], n1[0])
            if t1 < t0:
                t1 += 2 * np.pi
            t = np.linspace(t0, t1, 12)
            pts.append(b + offset * np.stack([np.cos(t), np.sin(t)], axis=1))
        out = np.concatenate(pts)
    else:  # inward: move each edge line in and intersect consecutive lines
        m = len(v)
        normals = []
        for i in range(m):
            e = v[(i + 1) % m] - v[i]
            nn = np.array([e[1], -e[0]]) / np.linalg.norm(e)
            normals.append(nn)
        out = []
        for i in range(m):
            n0, n1 = normals[i - 1], normals[i]
            p0, p1 = v[i - 1] + offset * n0, v[i] + offset * n1
            A = np.array([n0, n1]); b = np.array([n0 @ p0, n1 @ p1])
            out.append(np.linalg.solve(A, b))
        out = np.array(out)
    return np.vstack([out, out[:1]])


def draw_scenario(ax, scenario: Scenario, resolution: float = 0.02, risk_alpha: float = 1.0, colorbar: bool = True):
    """Draw the risk map, obstacles (nominal boundary, +-sigma band), start and goal on `ax`."""
    xs, ys, risk = risk_grid(scenario, resolution)
    im = ax.imshow(risk, origin="lower", extent=(xs[0], xs[-1], ys[0], ys[-1]), cmap="magma_r",
                   vmin=0.0, vmax=1.0, alpha=risk_alpha, interpolation="bilinear")
    if colorbar:
        ax.figure.colorbar(im, ax=ax, label="RiskMap (eq. 3)", fraction=0.035, pad=0.02)
    for i, o in enumerate(scenario.obstacles):
        outer, inner = _outline(o, o.sigma), _outline(o, -o.sigma)
        ax.fill(outer[:, 0], outer[:, 1], color="tab:red", alpha=0.18, lw=0)
        ax.plot(outer[:, 0], outer[:, 1], color="tab:red", lw=0.8, ls="--")
        ax.plot(inner[:, 0], inner[:, 1], color="tab:red", lw=0.6, ls=":")
        nominal = _outline(o, 0.0)
        ax.fill(nominal[:, 0], nominal[:, 1], color="0.35", alpha=0.9, lw=0)
        ax.plot(nominal[:, 0], nominal[:, 1], color="k", lw=1.0)
        c = nominal[:-1].mean(axis=0)
        ax.text(c[0], c[1], f"σ={o.sigma:g}", color="w", ha="center", va="center", fontsize=7)
    for state, label, color in ((scenario.start, "start", "tab:green"), (scenario.goal, "goal", "tab:blue")):
        ax.plot(state[0], state[1], "o", color=color, ms=7, mec="k")
        ax.annotate(label, state[:2], textcoords="offset points", xytext=(6, 6), fontsize=8)
    goal_circle = plt.Circle(scenario.goal[:2], scenario.goal_tolerance_position, fill=False, color="tab:blue", lw=1)
    ax.add_patch(goal_circle)
    W, H = scenario.workspace
    ax.set_xlim(0, W)
    ax.set_ylim(0, H)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    return ax


def save_risk_map(scenario: Scenario, out: Path, resolution: float = 0.02) -> Path:
    """Write the risk-map figure of `scenario` to `out` (PNG, PDF or SVG by extension)."""
    W, H = scenario.workspace
    fig, ax = plt.subplots(figsize=(8.0, 8.0 * H / W + 0.6))
    draw_scenario(ax, scenario, resolution)
    ax.set_title(f"{scenario.name}: RiskMap, nominal obstacles and ±σ bands")
    fig.tight_layout()
    out = Path(out)
    fig.savefig(out, dpi=130)
    plt.close(fig)
    return out

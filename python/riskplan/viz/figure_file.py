"""Writing a figure: one place for the file step every figure ends with."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def save_figure(fig, out, dpi: int = 120) -> Path:
    """Write ``fig`` to ``out`` (PNG, PDF or SVG by extension), close it, return the path."""
    out = Path(out)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out

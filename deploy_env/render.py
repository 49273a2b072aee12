"""Top-view frames of the deployment (hub, booms, membrane when present) drawn on matplotlib's Agg canvas."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from sim.viz.plots import draw_top_view  # noqa: E402


def top_view_rgb(pos: np.ndarray, hub_radius: float, hub_angle: float, extent: float, title: str,
                 size_px: int = 400) -> np.ndarray:
    """(size_px, size_px, 3) uint8 image of particle positions pos (n_booms, n_particles, 2), m."""
    fig = Figure(figsize=(4, 4), dpi=size_px / 4)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.02, 0.02, 0.96, 0.9))
    draw_top_view(ax, pos, hub_radius, hub_angle)
    ax.set_xlim(-extent, extent)
    ax.set_ylim(-extent, extent)
    ax.set_title(title, fontsize=9)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()

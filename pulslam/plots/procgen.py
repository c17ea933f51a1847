"""Contact sheets of generated worlds: a grid of small maps, one per seed."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from pulslam.atomic import write_with
from pulslam.plots.worlds import _format, world_image
from pulslam.sims.world import World


def plot_contact_sheet(worlds: Sequence[World], path: str | Path, *, columns: int = 4,
                       title: str | None = None, dpi: int = 110) -> None:
    """Draw ``worlds`` side by side (same grey levels as ``plot_world``; start 0 in red),
    each titled with its seed and free area, to an image file (written atomically).

    Each panel keeps its world's metres-per-inch scale within the panel, so shapes are not
    distorted; the panel title gives the size.
    """
    rows = max(1, math.ceil(len(worlds) / columns))
    fig = Figure(figsize=(3.2 * columns, 3.2 * rows + (0.5 if title else 0.0)))
    FigureCanvasAgg(fig)
    for k, world in enumerate(worlds):
        ax = fig.add_subplot(rows, columns, k + 1)
        ax.imshow(world_image(world), origin="lower", extent=world.extent, cmap="gray",
                  vmin=0.0, vmax=1.0, interpolation="nearest")
        x, y, theta = world.start_poses[0]
        arrow = 0.06 * max(world.size)
        ax.plot([x], [y], "o", color="tab:red", markersize=4)
        ax.plot([x, x + arrow * math.cos(theta)], [y, y + arrow * math.sin(theta)],
                color="tab:red", lw=1.5)
        width, height = world.size
        label = world.name.rsplit("/", 1)[-1]
        ax.set_title(f"{label}: {world.free_area:.0f} m², {width:.0f}×{height:.0f} m",
                     fontsize=8)
        ax.set_axis_off()
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.975 if title else 1.0))
    write_with(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format=_format(path)))

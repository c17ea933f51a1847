"""Figures of worlds: the occupancy raster, the ground-truth free region, start poses."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

from pulslam.atomic import write_with
from pulslam.sims.world import World
from pulslam.types import FloatArray

OCCUPIED_GREY = 0.0
FREE_GREY = 1.0
OTHER_GREY = 0.78
"""Grey levels of occupied cells, the reachable free region, and everything else (unknown,
unreachable pockets)."""


def world_image(world: World) -> FloatArray:
    """``(H, W) float64`` grey image (row 0 at the lowest y): occupied 0, free 1, other 0.78."""
    img = np.full(world.shape, OTHER_GREY)
    img[world.free_mask] = FREE_GREY
    img[world.occupancy] = OCCUPIED_GREY
    return img


def scale_bar_length(width_m: float) -> float:
    """A round scale-bar length (m) of about a fifth of ``width_m``: 1, 2 or 5 × 10^k."""
    target = max(width_m / 5.0, 1e-6)
    exp = math.floor(math.log10(target))
    for mult in (5.0, 2.0, 1.0):
        if mult * 10.0**exp <= target:
            return mult * 10.0**exp
    return 10.0**exp


def plot_world(world: World, path: str | Path, *, starts: FloatArray | None = None,
               title: str | None = None, dpi: int = 120) -> None:
    """Draw ``world`` to an image file at ``path`` (written atomically).

    Args:
        world: the world to draw (axes in metres, world frame).
        starts: ``(K, 3)`` poses to mark; default: the world's start poses.
        title: figure title; default: name and free area.
        dpi: resolution of the saved figure.
    """
    poses = world.start_poses if starts is None else np.atleast_2d(starts)
    width, height = world.size
    aspect = height / width if width > 0 else 1.0
    fig_w = 8.0
    fig = Figure(figsize=(fig_w, min(max(fig_w * aspect, 2.5), 12.0) + 0.6))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    ax.imshow(world_image(world), origin="lower", extent=world.extent, cmap="gray",
              vmin=0.0, vmax=1.0, interpolation="nearest")
    arrow = max(0.35, 0.04 * max(width, height))
    for k, (x, y, theta) in enumerate(poses):
        ax.plot([x], [y], "o", color="tab:red", markersize=6)
        ax.annotate("", xy=(x + arrow * math.cos(theta), y + arrow * math.sin(theta)),
                    xytext=(x, y), arrowprops={"arrowstyle": "->", "color": "tab:red",
                                               "lw": 1.8})
        if len(poses) > 1:
            ax.text(x, y, f" {k}", color="tab:red", fontsize=8, va="bottom")
    bar = scale_bar_length(width)
    label = f"{bar:g} m"
    ax.add_artist(AnchoredSizeBar(ax.transData, bar, label, "lower right", pad=0.4,
                                  color="tab:blue", frameon=True, size_vertical=bar / 40))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title or f"{world.name}: free area {world.free_area:.1f} m², "
                 f"{width:.1f} m × {height:.1f} m")
    fig.tight_layout()
    write_with(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format=_format(path)))


def _format(path: str | Path) -> str:
    suffix = Path(path).suffix.lower().lstrip(".")
    return suffix if suffix in ("png", "pdf", "svg", "jpg", "jpeg") else "png"

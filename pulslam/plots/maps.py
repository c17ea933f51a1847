"""Figures of SLAM maps: the final occupancy grid with the true and estimated trajectories.

Used by ``pulslam explore`` (``map.png``) and by the evaluation's per-trial figures.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pulslam.atomic import write_with
from pulslam.types import FloatArray


def map_image(state: NDArray[np.int8]) -> FloatArray:
    """``(H, W)`` grey levels for a grid state: unknown 0.75, free 1.0, occupied 0.0."""
    img = np.full(state.shape, 0.75)
    img[state == 0] = 1.0
    img[state >= 50] = 0.0
    return img


def plot_slam_map(
    path: str | os.PathLike[str],
    state: NDArray[np.int8],
    resolution: float,
    origin: FloatArray,
    true_path: FloatArray | None = None,
    estimated_path: FloatArray | None = None,
    title: str | None = None,
    goals: FloatArray | None = None,
    dpi: int = 150,
) -> None:
    """Draw a SLAM grid with trajectories and write it atomically to ``path`` (PNG, PDF…).

    Args:
        path: output file; its suffix chooses the format.
        state: ``(H, W) int8`` grid (−1 unknown, 0 free, 100 occupied), row grows with y.
        resolution: metres per cell.
        origin: ``(2,)`` world ``(x, y)`` of cell (0, 0)'s lower-left corner.
        true_path: ``(K, 2+)`` ground-truth positions (world frame), drawn in green.
        estimated_path: ``(K, 2+)`` SLAM estimates (world frame), drawn dashed in red.
        title: figure title.
        goals: ``(G, 2)`` world points to mark (e.g. blacklisted goals), drawn as crosses.
        dpi: resolution of raster outputs.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    h, w = state.shape
    extent = (
        float(origin[0]),
        float(origin[0] + w * resolution),
        float(origin[1]),
        float(origin[1] + h * resolution),
    )
    fig = Figure(figsize=(7.0, 7.0 * max(h, 1) / max(w, 1) + 0.8))
    ax = fig.add_subplot(1, 1, 1)
    ax.imshow(map_image(state), cmap="gray", vmin=0.0, vmax=1.0, origin="lower",
              extent=extent, interpolation="nearest")
    if true_path is not None and len(true_path):
        tp = np.asarray(true_path)
        ax.plot(tp[:, 0], tp[:, 1], "-", color="tab:green", lw=1.2, label="true")
        ax.plot(tp[0, 0], tp[0, 1], "o", color="tab:green", ms=5)
    if estimated_path is not None and len(estimated_path):
        ep = np.asarray(estimated_path)
        ax.plot(ep[:, 0], ep[:, 1], "--", color="tab:red", lw=1.0, label="estimated")
    if goals is not None and len(goals):
        g = np.asarray(goals)
        ax.plot(g[:, 0], g[:, 1], "x", color="tab:blue", ms=6, label="blacklisted")
    # Crop to the known part of the map (plus a margin).
    known = np.argwhere(state >= 0)
    if len(known):
        (r0, c0), (r1, c1) = known.min(axis=0), known.max(axis=0)
        m = 10
        ax.set_xlim(origin[0] + (c0 - m) * resolution, origin[0] + (c1 + m) * resolution)
        ax.set_ylim(origin[1] + (r0 - m) * resolution, origin[1] + (r1 + m) * resolution)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if title:
        ax.set_title(title)
    if true_path is not None or estimated_path is not None:
        ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    write_with(path, lambda p: fig.savefig(p, dpi=dpi, format=os.path.splitext(p)[1][1:] or None))


def plot_exploration_map(
    run: Any, path: str | os.PathLike[str], title: str | None = None,
    goals: FloatArray | None = None,
) -> None:
    """:func:`plot_slam_map` of an ``ExplorationRun``'s final grid and trajectories.

    The estimated trajectory is the backend's smoothed ``trajectory()`` when it has one
    (after loop closures), else the online estimates.
    """
    grid = run.grid
    est = None
    traj = getattr(run.backend, "trajectory", None)
    if callable(traj):
        est = np.asarray(traj())
    if est is None or len(est) == 0:
        est = run.estimated_path
    plot_slam_map(
        path, grid.state(), grid.resolution, np.asarray(grid.origin),
        true_path=run.true_path, estimated_path=est, title=title, goals=goals,
    )

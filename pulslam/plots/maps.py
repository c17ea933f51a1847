"""Figures of SLAM maps: the final occupancy grid with the true and estimated trajectories.

Used by ``pulslam explore`` (``map.png``), ``pulslam plot`` and the evaluation's trajectory
panels. The map key (free / unknown / occupied) and the legend sit below the map.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pulslam.plots import style
from pulslam.plots.style import (
    ESTIMATED_PATH_COLOUR,
    MAP_GREYS,
    OKABE_ITO,
    TRUE_PATH_COLOUR,
    legend_below,
    map_key_handles,
    new_figure,
)
from pulslam.types import FloatArray


def map_image(state: NDArray[np.int8]) -> FloatArray:
    """``(H, W)`` grey levels of a grid state (:data:`~pulslam.plots.style.MAP_GREYS`):
    unknown light grey, free white, occupied black."""
    img = np.full(state.shape, MAP_GREYS["unknown"])
    img[state == 0] = MAP_GREYS["free"]
    img[state >= 50] = MAP_GREYS["occupied"]
    return img


def known_extent(state: NDArray[np.int8], resolution: float, origin: FloatArray,
                 margin: int = 8) -> tuple[float, float, float, float] | None:
    """``(x0, x1, y0, y1)`` of the observed cells plus ``margin`` cells, or None if none."""
    known = np.argwhere(state >= 0)
    if not len(known):
        return None
    (r0, c0), (r1, c1) = known.min(axis=0), known.max(axis=0)
    ox, oy = float(origin[0]), float(origin[1])
    return (ox + (c0 - margin) * resolution, ox + (c1 + 1 + margin) * resolution,
            oy + (r0 - margin) * resolution, oy + (r1 + 1 + margin) * resolution)


def draw_map(ax: Any, state: NDArray[np.int8], resolution: float, origin: FloatArray,
             true_path: FloatArray | None = None, estimated_path: FloatArray | None = None,
             goals: FloatArray | None = None) -> list[Any]:
    """Draw a grid and its trajectories on ``ax``; return the legend handles (map key first)."""
    h, w = state.shape
    extent = (float(origin[0]), float(origin[0] + w * resolution),
              float(origin[1]), float(origin[1] + h * resolution))
    ax.imshow(map_image(state), cmap="gray", vmin=0.0, vmax=1.0, origin="lower",
              extent=extent, interpolation="nearest")
    handles = map_key_handles()
    if true_path is not None and len(true_path):
        tp = np.asarray(true_path)
        (line,) = ax.plot(tp[:, 0], tp[:, 1], "-", color=TRUE_PATH_COLOUR, lw=1.2,
                          label="true path")
        ax.plot(tp[0, 0], tp[0, 1], "o", color=TRUE_PATH_COLOUR, ms=5)
        handles.append(line)
    if estimated_path is not None and len(estimated_path):
        ep = np.asarray(estimated_path)
        (line,) = ax.plot(ep[:, 0], ep[:, 1], "--", color=ESTIMATED_PATH_COLOUR, lw=1.0,
                          label="SLAM estimate")
        handles.append(line)
    if goals is not None and len(goals):
        g = np.asarray(goals)
        (marks,) = ax.plot(g[:, 0], g[:, 1], "x", color=OKABE_ITO["reddish_purple"], ms=6,
                           label="blacklisted goal")
        handles.append(marks)
    ax.set_aspect("equal")
    return handles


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
) -> Any:
    """Draw a SLAM grid with trajectories and write it atomically to ``path``; return the
    figure.

    Args:
        path: output file; its suffix chooses the format (png, pdf, svg).
        state: ``(H, W) int8`` grid (−1 unknown, 0 free, 100 occupied), row grows with y.
        resolution: metres per cell.
        origin: ``(2,)`` world ``(x, y)`` of cell (0, 0)'s lower-left corner.
        true_path: ``(K, 2+)`` ground-truth positions (world frame), solid blue.
        estimated_path: ``(K, 2+)`` SLAM estimates (world frame), dashed orange.
        title: figure title.
        goals: ``(G, 2)`` world points to mark (e.g. blacklisted goals), drawn as crosses.
        dpi: resolution of raster outputs.
    """
    h, w = state.shape
    box = known_extent(state, resolution, origin)
    aspect = (box[3] - box[2]) / (box[1] - box[0]) if box is not None else h / max(w, 1)
    fig = new_figure(7.0, min(max(6.0 * aspect, 2.0), 9.0) + 1.5, layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    handles = draw_map(ax, state, resolution, origin, true_path, estimated_path, goals)
    if box is not None:
        ax.set_xlim(box[0], box[1])
        ax.set_ylim(box[2], box[3])
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if title:
        ax.set_title(title)
    legend_below(fig, handles)
    style.save_figure(fig, path, dpi)
    return fig


def plot_trace_map(trace: Any, path: str | os.PathLike[str], title: str | None = None,
                   goals: FloatArray | None = None, dpi: int = 150) -> Any:
    """:func:`plot_slam_map` of a saved :class:`~pulslam.trace.Trace`'s final map."""
    m = trace.final_map
    if "grid_state" not in m:
        from pulslam.errors import DataFormatError

        raise DataFormatError("this trace was saved without its final map (final_map=False)")
    return plot_slam_map(path, m["grid_state"], float(m["grid_resolution"][0]),
                         m["grid_origin"], true_path=m["true_path"],
                         estimated_path=m["estimated_path"], title=title, goals=goals, dpi=dpi)


def plot_exploration_map(
    run: Any, path: str | os.PathLike[str], title: str | None = None,
    goals: FloatArray | None = None, dpi: int = 150,
) -> Any:
    """:func:`plot_slam_map` of an ``ExplorationRun``'s final grid and trajectories.

    The estimated trajectory is the backend's smoothed ``trajectory()`` when it has one
    (after loop closures), else the online estimates.
    """
    from pulslam.trace import final_map_arrays

    m = final_map_arrays(run)
    return plot_slam_map(path, m["grid_state"], float(m["grid_resolution"][0]),
                         m["grid_origin"], true_path=m["true_path"],
                         estimated_path=m["estimated_path"], title=title, goals=goals, dpi=dpi)

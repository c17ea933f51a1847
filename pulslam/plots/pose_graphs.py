"""Pose-graph figures: vertices and edges of a planar graph before and after optimisation."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from pulslam.plots import style
from pulslam.types import FloatArray


def plot_pose_graph_before_after(
    before: FloatArray,
    after: FloatArray,
    edge_rows: np.ndarray,
    path: str | os.PathLike[str],
    *,
    title: str = "",
    truth: FloatArray | None = None,
) -> Path:
    """Write a two-panel figure (png, pdf or svg by ``path``'s suffix): the graph at its
    initial guess (left) and optimised (right).

    Args:
        before: ``(N, 3)`` initial poses (world frame, metres / radians).
        after: ``(N, 3)`` optimised poses.
        edge_rows: ``(M, 2)`` row indices into the pose arrays of each edge; edges between
            non-consecutive rows (loop closures) are drawn in red.
        path: the file to write (atomically).
        title: figure title.
        truth: optional ``(N, 3)`` ground truth drawn in grey in both panels.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 5.2), dpi=110)
    rows = np.asarray(edge_rows, dtype=np.int64).reshape(-1, 2)
    loops = np.abs(rows[:, 1] - rows[:, 0]) != 1
    for k, (poses, name) in enumerate(((before, "initial"), (after, "optimised"))):
        ax = fig.add_subplot(1, 2, k + 1)
        p = np.asarray(poses, dtype=np.float64)
        if truth is not None:
            ax.plot(truth[:, 0], truth[:, 1], color="0.75", lw=2.0, label="truth")
        if loops.any():
            segs = np.stack((p[rows[loops, 0], :2], p[rows[loops, 1], :2]), axis=1)
            ax.add_collection(LineCollection(list(segs), colors="tab:red", linewidths=0.4,
                                             alpha=0.5, label="loop closures"))
        ax.plot(p[:, 0], p[:, 1], color="tab:blue", lw=0.8, label="trajectory")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"{name} ({p.shape[0]} poses, {int(loops.sum())} loop edges)")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.legend(loc="best", fontsize=7)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    style.save_figure(fig, path, dpi=110)
    return Path(path)

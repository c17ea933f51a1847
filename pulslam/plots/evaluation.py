"""Figures of an evaluation: coverage curves with bands, trajectory panels per method."""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

from pulslam.atomic import write_with
from pulslam.plots.maps import map_image


def mean_band(
    curves: Sequence[np.ndarray], x_column: int, n_points: int = 200
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and standard deviation of coverage curves resampled on a common x axis.

    Args:
        curves: per trial ``(K, 3)`` arrays of (time s, path m, coverage).
        x_column: 0 for time, 1 for path length.
        n_points: samples of the common axis from 0 to the longest trial.

    Each trial's coverage is linearly interpolated and held at its final value after the
    trial ended (an ended exploration keeps the map it made).

    Returns:
        ``(x, mean, std)``, each ``(n_points,)``.
    """
    x_max = max(float(np.max(c[:, x_column])) for c in curves)
    x = np.linspace(0.0, max(x_max, 1e-9), n_points)
    ys = []
    for c in curves:
        cx = np.maximum.accumulate(c[:, x_column])  # path/time never decrease
        ys.append(np.interp(x, cx, c[:, 2], right=float(c[-1, 2])))
    stack = np.vstack(ys)
    return x, stack.mean(axis=0), stack.std(axis=0)


def plot_coverage_curves(
    path: str | os.PathLike[str],
    curves: dict[str, list[np.ndarray]],
    x: str = "time",
    title: str | None = None,
) -> None:
    """Coverage c_t against time or path length: mean per method with a ±1 std band.

    Args:
        path: output PNG.
        curves: method label → per-trial ``(K, 3)`` (time, path, coverage) arrays.
        x: ``"time"`` or ``"path"``.
        title: figure title.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    column = {"time": 0, "path": 1}[x]
    fig = Figure(figsize=(6.4, 4.2))
    ax = fig.add_subplot(1, 1, 1)
    for label, trials in curves.items():
        if not trials:
            continue
        xs, mean, std = mean_band(trials, column)
        ax.plot(xs, 100 * mean, label=f"{label} (n={len(trials)})")
        ax.fill_between(xs, 100 * (mean - std), 100 * (mean + std), alpha=0.2)
    ax.set_xlabel("time [s]" if x == "time" else "path length [m]")
    ax.set_ylabel("coverage c_t [%]")
    ax.set_ylim(0, 105)
    ax.grid(alpha=0.3)
    if title:
        ax.set_title(title)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    write_with(path, lambda p: fig.savefig(p, dpi=120, format="png"))


def plot_trajectories(
    path: str | os.PathLike[str],
    panels: Sequence[tuple[str, dict[str, np.ndarray]]],
    title: str | None = None,
) -> None:
    """One panel per method: final SLAM map with true (green) and estimated (red) paths.

    Args:
        path: output PNG.
        panels: ``(label, arrays)`` with the arrays stored per episode by the evaluation
            (``grid_state``, ``grid_origin``, ``grid_resolution``, ``true_path``,
            ``estimated_path``).
        title: figure title.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    n = max(len(panels), 1)
    fig = Figure(figsize=(4.2 * n, 4.4))
    for i, (label, arrays) in enumerate(panels):
        ax = fig.add_subplot(1, n, i + 1)
        state = arrays["grid_state"]
        res = float(arrays["grid_resolution"][0])
        ox, oy = (float(v) for v in arrays["grid_origin"])
        h, w = state.shape
        ax.imshow(map_image(state), cmap="gray", vmin=0, vmax=1, origin="lower",
                  extent=(ox, ox + w * res, oy, oy + h * res), interpolation="nearest")
        tp, ep = arrays["true_path"], arrays["estimated_path"]
        if len(tp):
            ax.plot(tp[:, 0], tp[:, 1], "-", color="tab:green", lw=1.0, label="true")
            ax.plot(tp[0, 0], tp[0, 1], "o", color="tab:green", ms=4)
        if len(ep):
            ax.plot(ep[:, 0], ep[:, 1], "--", color="tab:red", lw=0.8, label="estimated")
        known = np.argwhere(state >= 0)
        if len(known):
            (r0, c0), (r1, c1) = known.min(axis=0), known.max(axis=0)
            ax.set_xlim(ox + (c0 - 5) * res, ox + (c1 + 5) * res)
            ax.set_ylim(oy + (r0 - 5) * res, oy + (r1 + 5) * res)
        ax.set_aspect("equal")
        ax.set_title(label, fontsize=9)
        ax.tick_params(labelsize=7)
        if i == 0:
            ax.legend(loc="upper right", fontsize=7)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    write_with(path, lambda p: fig.savefig(p, dpi=120, format="png"))

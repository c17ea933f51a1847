"""Figures of an evaluation, drawn from saved episode traces (:mod:`pulslam.trace`).

* completeness against time or path length: mean per method with a ±1 std band; the
  measure is the table's map completeness, so the curve ends at the table's value;
* D-optimality of the pose covariance against time: median per method and the interquartile
  band, log scale;
* trajectory panels: one per method on a shared scale, with the map key below.

Every function returns the matplotlib figure it wrote (tests read the plotted arrays back).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from pulslam.plots import style
from pulslam.plots.maps import draw_map, known_extent
from pulslam.plots.style import legend_below, method_colours, method_label, new_figure

X_AXES = {"time": ("time", "time [s]"), "path": ("path_length", "path length [m]")}
"""``x`` choice → (trace column, axis label)."""


def mean_band(
    curves: Sequence[np.ndarray], x_column: int, n_points: int = 200
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and standard deviation of curves resampled on a common x axis.

    Args:
        curves: per trial ``(K, 3)`` arrays of (time s, path m, value).
        x_column: 0 for time, 1 for path length.
        n_points: samples of the common axis from 0 to the longest trial.

    Each trial is linearly interpolated and held at its final value after the trial ended
    (an ended exploration keeps the map it made).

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


def completeness_curve(trace: Any) -> np.ndarray:
    """``(K, 3)`` (time s, path m, completeness) of a :class:`~pulslam.trace.Trace`."""
    return np.column_stack((trace["time"], trace["path_length"], trace["completeness"]))


def plot_completeness(
    path: str | os.PathLike[str],
    traces: Mapping[str, Sequence[Any]],
    x: str = "time",
    title: str | None = None,
    labels: Mapping[str, str] | None = None,
    dpi: int = 150,
) -> Any:
    """Map completeness against time or path length, mean ± 1 std over trials per method.

    Args:
        path: output file (png, pdf or svg by suffix).
        traces: method → its trials' traces, in legend order.
        x: ``"time"`` or ``"path"``.
        title: figure title.
        labels: method → legend label (default: the method's display name).
        dpi: resolution of raster outputs.
    """
    column = 0 if x == "time" else 1
    fig = new_figure(6.4, 4.6, layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    colours = method_colours(traces)
    for method, trials in traces.items():
        if not trials:
            continue
        xs, mean, std = mean_band([completeness_curve(t) for t in trials], column)
        _band(ax, xs, 100 * mean, 100 * (mean - std), 100 * np.minimum(mean + std, 1.0),
              colours[method], f"{method_label(method, labels)} (n={len(trials)})")
    ax.set_xlabel(X_AXES[x][1])
    ax.set_ylabel("map completeness [%]")
    ax.set_ylim(0, 101)
    return _finish(fig, ax, title, path, dpi)


def _band(ax: Any, x: np.ndarray, mid: np.ndarray, low: np.ndarray, high: np.ndarray,
          colour: str, label: str) -> None:
    ax.plot(x, mid, color=colour, lw=1.6, label=label)
    ax.fill_between(x, low, high, color=colour, alpha=0.18, linewidth=0)


def _finish(fig: Any, ax: Any, title: str | None, path: str | os.PathLike[str],
            dpi: int) -> Any:
    """Common end of the curve figures: grid, title, the legend below, atomic save."""
    ax.set_xlim(left=0)
    ax.grid(alpha=0.3, which="both")
    if title:
        ax.set_title(title)
    legend_below(fig, ax.get_legend_handles_labels()[0], ncol=3)
    style.save_figure(fig, path, dpi)
    return fig


def plot_dopt(
    path: str | os.PathLike[str],
    traces: Mapping[str, Sequence[Any]],
    title: str | None = None,
    labels: Mapping[str, str] | None = None,
    dpi: int = 150,
    n_points: int = 200,
) -> Any:
    """D-optimality ``f(Σ)`` of the pose covariance against time: median over trials and the
    25–75 % band per method, on a log axis (each trial held at its last value after it ended).
    """
    fig = new_figure(6.4, 4.6, layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    colours = method_colours(traces)
    for method, trials in traces.items():
        if not trials:
            continue
        t_max = max(float(np.max(t["time"])) for t in trials)
        grid = np.linspace(0.0, max(t_max, 1e-9), n_points)
        ys = np.vstack([np.interp(grid, np.maximum.accumulate(t["time"]), t["d_opt"],
                                  right=float(t["d_opt"][-1])) for t in trials])
        low, mid, high = np.percentile(ys, [25.0, 50.0, 75.0], axis=0)
        _band(ax, grid, mid, low, high, colours[method],
              f"{method_label(method, labels)} (n={len(trials)})")
    if any(np.any(np.asarray(t["d_opt"]) > 0) for ts in traces.values() for t in ts):
        ax.set_yscale("log")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("D-optimality f(Σ) of the pose covariance")
    return _finish(fig, ax, title, path, dpi)


def plot_trajectories(
    path: str | os.PathLike[str],
    panels: Sequence[tuple[str, Any]],
    title: str | None = None,
    dpi: int = 150,
) -> Any:
    """One panel per method, all on the same scale: the final SLAM map with the true path
    (solid blue) and the SLAM estimate (dashed orange); the map key sits below.

    Args:
        path: output file (png, pdf or svg by suffix).
        panels: ``(panel title, trace)``; each trace must carry its final map.
        title: figure title.
        dpi: resolution of raster outputs.
    """
    n = max(len(panels), 1)
    boxes = [b for _, t in panels if (b := known_extent(
        t.final_map["grid_state"], float(t.final_map["grid_resolution"][0]),
        t.final_map["grid_origin"])) is not None]
    union = np.array(boxes) if boxes else None
    aspect = 1.0 if union is None else float(
        (union[:, 3].max() - union[:, 2].min()) / (union[:, 1].max() - union[:, 0].min()))
    # one panel's height follows the shared extent, so no panel is padded with blank space
    fig = new_figure(3.6 * n + 0.6, min(max(3.6 * aspect, 1.5), 8.0) + 1.6,
                     layout="constrained")
    axes = fig.subplots(1, n, sharex=True, sharey=True, squeeze=False)[0]
    handles: list[Any] = []
    for ax, (label, trace) in zip(axes, panels, strict=False):
        m = trace.final_map
        handles = draw_map(ax, m["grid_state"], float(m["grid_resolution"][0]),
                           m["grid_origin"], m["true_path"], m["estimated_path"]) or handles
        ax.set_title(label, fontsize=9)
        ax.set_xlabel("x [m]")
        ax.tick_params(labelsize=7)
    axes[0].set_ylabel("y [m]")
    if union is not None:
        axes[0].set_xlim(float(union[:, 0].min()), float(union[:, 1].max()))
        axes[0].set_ylim(float(union[:, 2].min()), float(union[:, 3].max()))
    if title:
        fig.suptitle(title)
    legend_below(fig, handles)
    style.save_figure(fig, path, dpi)
    return fig

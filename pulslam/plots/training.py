"""Training curves of the ablation (paper: "Ablation Experiment" figures).

Four panels against training episodes: mean episode reward, episode time (simulated s),
coverage at episode end and path length (m). One colour per curve (baseline blue, LSD green,
full vermillion; Okabe–Ito); the raw per-episode values are drawn faint and a trailing moving
average on top.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pulslam.errors import InvalidArgumentError
from pulslam.plots import style
from pulslam.plots.style import OKABE_ITO
from pulslam.training.episodes import EpisodeRow

VARIANT_COLOURS: dict[str, str] = {"baseline": OKABE_ITO["blue"],
                                   "lsd": OKABE_ITO["bluish_green"],
                                   "full": OKABE_ITO["vermillion"]}
"""Colours of the three variants (the paper's blue / green / red, from the colour-blind-safe
Okabe–Ito palette)."""
_FALLBACK = (OKABE_ITO["orange"], OKABE_ITO["reddish_purple"], OKABE_ITO["sky_blue"],
             OKABE_ITO["black"], OKABE_ITO["yellow"])

PANELS: tuple[tuple[str, str], ...] = (
    ("reward", "episode reward"),
    ("sim_time", "episode time (s)"),
    ("coverage", "coverage at episode end"),
    ("path_length", "distance (m)"),
)
"""``(EpisodeRow attribute, axis label)`` of each panel."""


@dataclass(frozen=True)
class Curve:
    """One training run to draw: a label, its variant (for the colour) and its episodes."""

    label: str
    variant: str
    rows: Sequence[EpisodeRow]


def moving_average(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over the last ``min(window, i + 1)`` values: ``(n,)`` → ``(n,)``."""
    if window < 1:
        raise InvalidArgumentError(f"smoothing window must be >= 1, got {window}")
    x = np.asarray(values, dtype=np.float64)
    if x.size == 0:
        return x
    csum = np.concatenate(([0.0], np.cumsum(x)))
    idx = np.arange(1, x.size + 1)
    lo = np.maximum(0, idx - window)
    return (csum[idx] - csum[lo]) / (idx - lo)


def plot_training(
    curves: Sequence[Curve], path: str | os.PathLike[str], window: int = 50, dpi: int = 120
) -> None:
    """Draw the four ablation panels for ``curves`` and write them atomically to ``path``
    (png, pdf or svg by its suffix)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    if not curves:
        raise InvalidArgumentError("plot_training needs at least one run")
    moving_average(np.zeros(1), window)  # validates window
    fig = Figure(figsize=(11, 7.5), constrained_layout=True)
    axes = fig.subplots(2, 2).ravel()
    fallback = iter(_FALLBACK * 20)
    colours: dict[str, str] = {}
    for curve in curves:
        colour = VARIANT_COLOURS.get(curve.variant)
        if colour is None or colour in colours.values():
            colour = colours.get(curve.label) or next(fallback)
        colours[curve.label] = colour
        episodes = np.array([r.episode for r in curve.rows], dtype=np.int64)
        for ax, (attr, _) in zip(axes, PANELS, strict=True):
            values = np.array([getattr(r, attr) for r in curve.rows], dtype=np.float64)
            if values.size == 0:
                continue
            ax.plot(episodes, values, color=colour, alpha=0.18, linewidth=0.6)
            ax.plot(episodes, moving_average(values, window), color=colour, linewidth=1.8,
                    label=f"{curve.label} ({len(values)} ep.)")
    for ax, (_, ylabel) in zip(axes, PANELS, strict=True):
        ax.set_xlabel("training episode")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize="small")
    fig.suptitle(f"PPO training (faint: per episode; bold: moving mean over {window} episodes)")
    style.save_figure(fig, path, dpi)


# ------------------------------------------------------------------ groups of runs (sweeps)
BANDS: tuple[str, ...] = ("bootstrap", "minmax")
"""Bands of :func:`plot_training_groups`: ``bootstrap`` = 95 % percentile-bootstrap interval
of the mean over runs; ``minmax`` = the lowest and highest run."""

BOOTSTRAP_RESAMPLES = 2000
"""Resamples of the bootstrap band (seeded, so a figure is reproducible)."""


@dataclass(frozen=True)
class RunCurves:
    """One run of a group: its episodes and, optionally, its greedy evaluations as
    ``(timestep, mean completeness)`` pairs."""

    rows: Sequence[EpisodeRow]
    evaluations: Sequence[tuple[int, float]] = ()


@dataclass(frozen=True)
class CurveGroup:
    """Runs drawn as one mean curve with a band (e.g. the seeds of one variant)."""

    label: str
    variant: str
    runs: Sequence[RunCurves]


def mean_band(values: np.ndarray, band: str = "bootstrap", confidence: float = 0.95,
              resamples: int = BOOTSTRAP_RESAMPLES, seed: int = 0
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over runs and a band: ``values (runs, points)`` → ``(mean, low, high)``, each
    ``(points,)``.

    ``bootstrap``: the ``confidence`` percentile interval of the mean over ``resamples``
    resamples of the runs with replacement (``numpy`` generator seeded with ``seed``); with one
    run the band is the run itself. ``minmax``: the pointwise lowest and highest run.
    """
    x = np.asarray(values, dtype=np.float64)
    if x.ndim != 2 or x.shape[0] < 1:
        raise InvalidArgumentError(f"mean_band needs a (runs, points) array, got {x.shape}")
    if band not in BANDS:
        raise InvalidArgumentError(f"band {band!r}: use one of {', '.join(BANDS)}")
    mean = x.mean(axis=0)
    if band == "minmax":
        return mean, x.min(axis=0), x.max(axis=0)
    if not 0.0 < confidence < 1.0:
        raise InvalidArgumentError(f"confidence must be in (0, 1), got {confidence}")
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, x.shape[0], size=(resamples, x.shape[0]))
    means = x[picks].mean(axis=1)  # (resamples, points)
    tail = (1.0 - confidence) / 2.0 * 100.0
    low, high = np.percentile(means, [tail, 100.0 - tail], axis=0)
    return mean, low, high


def _smoothed_on_grid(runs: Sequence[RunCurves], attr: str, window: int,
                      points: int) -> tuple[np.ndarray, np.ndarray] | None:
    """Each run's moving average of ``attr`` against env steps, interpolated on the steps all
    runs cover: ``(grid (points,), values (runs, points))``, or None if they share none."""
    series = []
    for run in runs:
        if not run.rows:
            continue
        steps = np.array([r.timestep for r in run.rows], dtype=np.float64)
        values = np.array([getattr(r, attr) for r in run.rows], dtype=np.float64)
        series.append((steps, moving_average(values, window)))
    return _on_common_grid(series, points)


def _on_common_grid(series: Sequence[tuple[np.ndarray, np.ndarray]],
                    points: int) -> tuple[np.ndarray, np.ndarray] | None:
    if not series:
        return None
    start = max(float(s[0]) for s, _ in series)
    end = min(float(s[-1]) for s, _ in series)
    if end < start:
        return None
    grid = np.linspace(start, end, points) if end > start else np.array([start])
    return grid, np.stack([np.interp(grid, s, v) for s, v in series])


def plot_training_groups(
    groups: Sequence[CurveGroup], path: str | os.PathLike[str], window: int = 50,
    band: str = "bootstrap", points: int = 200, dpi: int = 120,
) -> None:
    """Mean ± band over each group's runs against env steps; write a PNG atomically.

    Panels: the four of :func:`plot_training` (each run smoothed over ``window`` episodes,
    then interpolated on the env steps every run of the group reached) and the greedy
    evaluations' mean completeness. The band is :func:`mean_band`'s ``band``; the title says
    which. The format (png, pdf, svg) follows ``path``'s suffix.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    if not groups:
        raise InvalidArgumentError("plot_training_groups needs at least one group")
    moving_average(np.zeros(1), window)  # validates window
    mean_band(np.zeros((1, 1)), band)  # validates band
    fig = Figure(figsize=(15, 7.5), constrained_layout=True)
    axes = fig.subplots(2, 3).ravel()
    fallback = iter(_FALLBACK * 20)
    used: set[str] = set()
    handles: dict[str, object] = {}
    for group in groups:
        colour = VARIANT_COLOURS.get(group.variant)
        if colour is None or colour in used:
            colour = next(fallback)
        used.add(colour)
        label = f"{group.label} (n={len(group.runs)})"
        panels = [
            (ax, _smoothed_on_grid(group.runs, attr, window, points))
            for ax, (attr, _) in zip(axes, PANELS, strict=False)
        ]
        evals = [(np.array([t for t, _ in r.evaluations], dtype=np.float64),
                  np.array([c for _, c in r.evaluations], dtype=np.float64))
                 for r in group.runs if r.evaluations]
        panels.append((axes[4], _on_common_grid(evals, points)))
        for ax, curves in panels:
            if curves is None:
                continue
            grid, values = curves
            mean, low, high = mean_band(values, band)
            (line,) = ax.plot(grid, mean, color=colour, linewidth=1.8, label=label)
            handles.setdefault(label, line)
            ax.fill_between(grid, low, high, color=colour, alpha=0.2, linewidth=0)
    labels = [ylabel for _, ylabel in PANELS] + ["greedy evaluation: mean completeness"]
    for ax, ylabel in zip(axes, labels, strict=False):
        ax.set_xlabel("env steps")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    axes[5].axis("off")  # the sixth panel holds the legend
    if handles:
        axes[5].legend(list(handles.values()), list(handles), loc="center")
    else:
        axes[5].text(0.5, 0.5, "no env steps shared by the runs of a group", ha="center")
    what = ("95 % bootstrap interval of the mean over runs" if band == "bootstrap"
            else "min-max over runs")
    fig.suptitle(f"PPO training: mean over runs (moving mean over {window} episodes); "
                 f"band: {what}")
    style.save_figure(fig, path, dpi)

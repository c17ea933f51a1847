"""Training curves of the ablation (paper: "Ablation Experiment" figures).

Four panels against training episodes: mean episode reward, episode time (simulated s),
coverage at episode end and path length (m). One colour per curve (the paper's: baseline blue,
LSD green, full red); the raw per-episode values are drawn faint and a trailing moving average
on top.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pulslam.atomic import write_with
from pulslam.errors import InvalidArgumentError
from pulslam.training.episodes import EpisodeRow

VARIANT_COLOURS: dict[str, str] = {"baseline": "tab:blue", "lsd": "tab:green", "full": "tab:red"}
"""The paper's colours of the three variants."""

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
    """Draw the four ablation panels for ``curves`` and write a PNG atomically to ``path``."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    if not curves:
        raise InvalidArgumentError("plot_training needs at least one run")
    moving_average(np.zeros(1), window)  # validates window
    fig = Figure(figsize=(11, 7.5), constrained_layout=True)
    axes = fig.subplots(2, 2).ravel()
    fallback = iter(["tab:purple", "tab:orange", "tab:brown", "tab:pink", "tab:gray"] * 10)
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
    write_with(path, lambda tmp: fig.savefig(tmp, format="png", dpi=dpi))

"""PUR's uncertainty term over real episodes: literal ``tanh(η / f(Σ))`` vs scaled.

Drives the frontier explorer (a fixed, policy-independent driver) through a few worlds with a
SLAM backend, records the D-optimality ``f(Σ)`` of every step and reports the distribution
of ``tanh(η·f_ref / f(Σ))`` for ``f_ref = 1`` (eq. 1 literally) and for the shipped ``pul``
preset's ``reward.uncertainty_scale``. Writes ``benchmarks/results/pur_uncertainty.json`` and
``docs/figures/pur-uncertainty.png``.

    python benchmarks/pur_uncertainty.py [--backend gtsam] [--max-time 300]
"""

from __future__ import annotations

import argparse
import json
import math
from datetime import date
from pathlib import Path

import numpy as np
from provenance import short_commit

from pulslam.config import load_config
from pulslam.explore.base import make_explorer
from pulslam.explore.runner import run_episode
from pulslam.run import ExplorationRun

ROOT = Path(__file__).resolve().parents[1]
WORLDS = ("env2", "env3", "env4", "generated:rooms/1000000", "generated:house/1000000")


def drive(world: str, backend: str, max_time: float, seed: int) -> np.ndarray:
    """``(K,)`` f(Σ) of every step of one frontier episode."""
    cfg = load_config()
    run = ExplorationRun(world, backend, cfg, seed=seed)
    run.reset(seed=seed)
    values: list[float] = []
    run_episode(run, make_explorer("frontier", cfg, seed=seed), max_time=max_time,
                on_step=lambda r, rep: values.append(float(rep.d_opt)))
    return np.asarray(values)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backend", default="gtsam")
    parser.add_argument("--max-time", type=float, default=300.0)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    preset = load_config(ROOT / "pulslam" / "presets" / "pul.yaml")
    scale = preset.reward.uncertainty_scale
    eta = preset.reward.eta
    rows = []
    all_f: list[np.ndarray] = []
    for world in WORLDS:
        f = drive(world, args.backend, args.max_time, args.seed)
        all_f.append(f)
        lit = np.tanh(eta / np.maximum(f, 1e-300))
        scaled = np.tanh(eta * scale / np.maximum(f, 1e-300))
        rows.append({
            "world": world, "steps": int(f.size),
            "f_quantiles": dict(zip(("q05", "q50", "q95"),
                                    np.quantile(f, [0.05, 0.5, 0.95]).tolist(), strict=True)),
            "literal_min": float(lit.min()), "literal_share_exactly_1": float(np.mean(lit == 1.0)),
            "scaled_quantiles": dict(zip(("q05", "q50", "q95"),
                                         np.quantile(scaled, [0.05, 0.5, 0.95]).tolist(),
                                         strict=True)),
        })
        print(f"{world:26s} steps {f.size:5d}  f(Σ) median {np.median(f):.2e}  literal min "
              f"{lit.min():.6f}  scaled q05/q50/q95 "
              f"{np.quantile(scaled, 0.05):.2f}/{np.median(scaled):.2f}/"
              f"{np.quantile(scaled, 0.95):.2f}")
    rev = short_commit()
    out = {"date": date.today().isoformat(), "commit": rev, "backend": args.backend,
           "max_time": args.max_time, "seed": args.seed, "eta": eta, "f_ref": scale,
           "worlds": rows}
    (ROOT / "benchmarks" / "results").mkdir(exist_ok=True)
    (ROOT / "benchmarks" / "results" / "pur_uncertainty.json").write_text(
        json.dumps(out, indent=2) + "\n")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f = np.concatenate(all_f)
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2), constrained_layout=True)
    bins = np.linspace(0, 1, 41)
    axes[0].hist(np.tanh(eta / np.maximum(f, 1e-300)), bins=bins, color="#0072B2")
    axes[0].set_title("literal: tanh(η / f(Σ))")
    axes[1].hist(np.tanh(eta * scale / np.maximum(f, 1e-300)), bins=bins, color="#D55E00")
    axes[1].set_title(f"scaled: tanh(η·{scale:g} / f(Σ))")
    for ax in axes:
        ax.set_xlabel("uncertainty term")
        ax.set_ylabel("steps")
    fig.suptitle(f"PUR uncertainty term over {f.size} frontier-driven steps "
                 f"({args.backend}; {', '.join(WORLDS)})", fontsize=8)
    path = ROOT / "docs" / "figures" / "pur-uncertainty.png"
    fig.savefig(path, dpi=150)
    print(f"wrote {path} (f_ref = {scale:g}; tanh at f = f_ref: {math.tanh(eta):.3f})")


if __name__ == "__main__":
    main()

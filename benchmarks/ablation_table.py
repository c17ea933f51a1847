"""Convergence and final behaviour of training runs, from their ``episodes.csv``.

For each run folder: the number of episodes, the first episode (and env step) at which the
trailing ``--window``-episode mean coverage reaches 0.8 / 0.9 / 0.95, and the last ``--last``
episodes' coverage (mean ± std), return, simulated time, distance and end reasons. Used for
the ablation tables in ``docs/training.md``.

    python benchmarks/ablation_table.py runs/abl-baseline-s1 runs/abl-lsd-s1 runs/ents5-s1
        [--window 50] [--last 200] [--json FILE]
"""

from __future__ import annotations

import argparse
import csv
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from pulslam.atomic import write_json

THRESHOLDS = (0.8, 0.9, 0.95)


def summarise(folder: Path, window: int, last: int) -> dict[str, Any]:
    """The table row of one run folder."""
    with (folder / "episodes.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        raise SystemExit(f"{folder}/episodes.csv: no episodes")
    coverage = np.array([float(r["coverage"]) for r in rows])
    steps = np.array([int(r["timestep"]) for r in rows])
    trailing = np.convolve(coverage, np.ones(window) / window, mode="valid")
    first: dict[str, Any] = {}
    for t in THRESHOLDS:
        hit = np.nonzero(trailing >= t)[0]
        k = int(hit[0]) + window - 1 if hit.size else None  # index of the window's last episode
        first[str(t)] = None if k is None else {"episode": k + 1, "timestep": int(steps[k])}
    tail = rows[-last:]
    return {
        "run": str(folder), "variant": rows[0]["variant"], "episodes": len(rows),
        "first_mean_coverage_at_or_above": first,
        "last": len(tail),
        "coverage_mean": float(np.mean([float(r["coverage"]) for r in tail])),
        "coverage_std": float(np.std([float(r["coverage"]) for r in tail])),
        "reward_mean": float(np.mean([float(r["reward"]) for r in tail])),
        "reward_std": float(np.std([float(r["reward"]) for r in tail])),
        "sim_time_mean": float(np.mean([float(r["sim_time"]) for r in tail])),
        "path_length_mean": float(np.mean([float(r["path_length"]) for r in tail])),
        "ends": dict(Counter(r["termination_reason"] for r in tail)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--window", type=int, default=50)
    parser.add_argument("--last", type=int, default=200)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    table = [summarise(folder, args.window, args.last) for folder in args.runs]
    for s in table:
        firsts = " / ".join(
            "never" if v is None else f"{v['episode']} ({v['timestep'] / 1000:.0f}k)"
            for v in s["first_mean_coverage_at_or_above"].values()
        )
        print(f"{s['variant']:>8} {s['run']}: {s['episodes']} episodes; first "
              f"{args.window}-episode "
              f"mean coverage >= 0.8 / 0.9 / 0.95 at {firsts}; last {s['last']}: coverage "
              f"{s['coverage_mean']:.3f} ± {s['coverage_std']:.3f}, return "
              f"{s['reward_mean']:.0f} ± {s['reward_std']:.0f}, {s['sim_time_mean']:.1f} s, "
              f"{s['path_length_mean']:.1f} m, ends {s['ends']}")
    if args.json is not None:
        write_json(args.json, {"benchmark": "ablation_table", "window": args.window,
                               "last": args.last, "runs": table})


if __name__ == "__main__":
    main()

"""Evaluate a trained policy as an explorer: completeness, time, path length, collisions.

Runs the policy deterministically (greedy actions) on each world for each seed with the
given SLAM backend, through the common episode loop (``run_episode``: collision ends the
episode, LSD's map-update stagnation is the policy's own stop, ``--max-time`` caps it), and
prints per-world means. Used for the numbers in ``pulslam/policies/*/README.md``.

    python benchmarks/eval_policy.py [--model full] [--worlds env1,env2,env3,env4]
        [--seeds 10] [--backend gtsam] [--max-time 1000] [--sample] [--json FILE]
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table

from pulslam.atomic import write_json
from pulslam.config import load_config
from pulslam.explore.policy import PolicyExplorer, load_policy
from pulslam.explore.runner import run_episode
from pulslam.run import ExplorationRun


def evaluate(model: str, worlds: list[str], seeds: int, backend: str, max_time: float,
             stop_on: tuple[str, ...], sample: bool = False) -> list[dict[str, Any]]:
    """One episode per (world, seed); returns the per-episode summaries."""
    policy = load_policy(model)
    episodes: list[dict[str, Any]] = []
    for world in worlds:
        for seed in range(seeds):
            run = ExplorationRun(world, backend, load_config(), seed=seed)
            run.reset(seed=seed)
            explorer = PolicyExplorer(policy, stop_on=stop_on, sample=sample, seed=seed)
            result = run_episode(run, explorer, max_time=max_time)
            row = dict(result.to_dict(), world=world, seed=seed)
            episodes.append(row)
    return episodes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="full")
    parser.add_argument("--worlds", default="env1")
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--backend", default="gtsam")
    parser.add_argument("--max-time", type=float, default=1000.0)
    parser.add_argument("--stop-on", default="map_stagnation")
    parser.add_argument("--sample", action="store_true",
                        help="sample actions (seeded) instead of the greedy action")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    worlds = [w for w in args.worlds.split(",") if w]
    stop_on = tuple(s for s in args.stop_on.split(",") if s)
    episodes = evaluate(args.model, worlds, args.seeds, args.backend, args.max_time, stop_on,
                        args.sample)
    mode = "sampled" if args.sample else "greedy"
    table = Table(title=f"policy {args.model} ({args.backend}, {args.seeds} seeds, {mode})")
    for col in ("world", "completeness", "min", "time s", "path m", "collision rate",
                "reasons"):
        table.add_column(col, justify="right")
    summary = []
    for world in worlds:
        rows = [e for e in episodes if e["world"] == world]
        comp = np.array([e["completeness"] for e in rows])
        collided = np.array([e["termination_reason"] == "collision" for e in rows])
        reasons: dict[str, int] = {}
        for e in rows:
            reasons[e["termination_reason"]] = reasons.get(e["termination_reason"], 0) + 1
        entry = {
            "world": world,
            "completeness_mean": float(comp.mean()),
            "completeness_min": float(comp.min()),
            "time_s_mean": float(np.mean([e["time_s"] for e in rows])),
            "path_m_mean": float(np.mean([e["path_m"] for e in rows])),
            "collision_rate": float(collided.mean()),
            "reasons": reasons,
        }
        summary.append(entry)
        table.add_row(world, f"{entry['completeness_mean']:.3f}",
                      f"{entry['completeness_min']:.3f}",
                      f"{entry['time_s_mean']:.1f}", f"{entry['path_m_mean']:.1f}",
                      f"{entry['collision_rate']:.2f}",
                      ", ".join(f"{k}:{v}" for k, v in sorted(reasons.items())))
    Console().print(table)
    if args.json is not None:
        write_json(args.json, {"summary": summary, "episodes": episodes,
                               "model": args.model, "backend": args.backend})


if __name__ == "__main__":
    main()

"""Fingerprint seeded frontier / RRT episodes, to check a refactor keeps them bit-identical.

Runs each (method, world, seed) episode and records a SHA-256 of the true and estimated
trajectories and of the final map's log-odds, plus the end metrics. Run it before and after
a change and compare the JSON files (``--compare OLD.json``)::

    python benchmarks/explore_fingerprint.py --out /tmp/after.json --compare /tmp/before.json
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np


def fingerprint(method: str, world: str, seed: int, backend: str, max_time: float) -> dict:
    """One episode's hashes and metrics."""
    from pulslam.config import load_config
    from pulslam.explore.base import make_explorer
    from pulslam.explore.runner import run_episode
    from pulslam.run import ExplorationRun
    from pulslam.sims import load_world

    cfg = load_config(None, ())
    run = ExplorationRun(load_world(world), backend=backend, config=cfg, seed=seed)
    run.reset(seed=seed)
    explorer = make_explorer(method, cfg, seed=seed)
    result = run_episode(run, explorer, max_time=max_time)
    metrics = result.to_dict()
    for key in ("wall_seconds", "explorer_seconds"):
        metrics.pop(key, None)
    return {
        "true_path": hashlib.sha256(np.asarray(run.true_path, np.float64).tobytes()).hexdigest(),
        "est_path": hashlib.sha256(
            np.asarray(getattr(run, "estimated_path", []), np.float64).tobytes()
        ).hexdigest(),
        "grid": hashlib.sha256(np.ascontiguousarray(run.grid.log_odds).tobytes()).hexdigest(),
        "metrics": metrics,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--compare", type=Path)
    parser.add_argument("--worlds", default="env1,env2,env3,env4")
    parser.add_argument("--methods", default="frontier,rrt")
    parser.add_argument("--seeds", default="0,1")
    parser.add_argument("--backend", default="gtsam")
    parser.add_argument("--max-time", type=float, default=150.0)
    args = parser.parse_args()
    results = {}
    for method in args.methods.split(","):
        for world in args.worlds.split(","):
            for seed in (int(s) for s in args.seeds.split(",")):
                key = f"{method}/{world}/{seed}"
                results[key] = fingerprint(method, world, seed, args.backend, args.max_time)
                m = results[key]["metrics"]
                print(f"{key}: {m['termination_reason']} steps={m['steps']} "
                      f"completeness={m['completeness']:.4f}", flush=True)
    args.out.write_text(json.dumps(results, indent=1, sort_keys=True, default=str))
    if args.compare is None:
        return 0
    old = json.loads(args.compare.read_text())
    differ = [k for k in results if old.get(k) != json.loads(json.dumps(results[k], default=str))]
    print("identical" if not differ else f"DIFFER: {differ}")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())

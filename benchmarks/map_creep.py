"""How much a *complete* map keeps growing: the per-step map increment Δc_t before and after
completion, and how long LSD's map stagnation then takes to fire.

Drives a trained policy greedily in env1 (the common episode loop, as
``benchmarks/eval_policy.py``) and splits each episode's steps at the first step whose
completeness reaches ``--complete`` (0.995): before it the map grows by real exploration,
after it only by lidar range noise (wall cells hit a little deeper, cells behind cylinders).
Prints the percentiles of Δc_t in cells, the share of steps at or below a few candidate noise
floors, and the simulated time from completion to the episode's end. This is the measurement
behind ``reward.increment_floor`` / ``lsd.increment_floor`` (docs/paper-choices.md).

    python benchmarks/map_creep.py [--model full-ent] [--seeds 3] [--backend gtsam]
        [--set key=value …] [--json benchmarks/results/map_creep.json]
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from pulslam.atomic import write_json
from pulslam.config import load_config
from pulslam.explore.policy import LoadedPolicy, PolicyExplorer, load_policy
from pulslam.explore.runner import run_episode
from pulslam.run import ExplorationRun

PERCENTILES = (50, 75, 90, 95, 99)
FLOORS_CELLS = (0, 2, 5, 10, 20)


def episode(policy: LoadedPolicy, seed: int, backend: str, complete: float,
            overrides: tuple[str, ...] = ()) -> dict[str, Any]:
    """One greedy env1 episode: Δc_t per step (cells) before and after completion."""
    run = ExplorationRun("env1", backend, load_config(overrides=overrides), seed=seed)
    run.reset(seed=seed)
    rows: list[tuple[float, float]] = []
    seen_at_completion: list[np.ndarray] = []

    def on_step(r: ExplorationRun, rep: object) -> None:
        rows.append((r.completeness(), float(rep.delta_area)))  # type: ignore[attr-defined]
        if not seen_at_completion and rows[-1][0] >= complete:
            grid = r.backend.grid
            seen_at_completion.append(grid.cell_to_world(np.argwhere(grid.observed_mask())))

    result = run_episode(run, PolicyExplorer(policy), max_time=1000.0, on_step=on_step)
    new_free, new_other = _new_cells(run, seen_at_completion)
    cell_area = run.backend.grid.resolution ** 2
    done = np.array([c for c, _ in rows]) >= complete
    cells = np.array([d for _, d in rows]) / cell_area
    k = int(np.argmax(done)) if done.any() else len(rows)
    return {
        "seed": seed, "termination_reason": result.termination_reason, "steps": len(rows),
        "completion_step": k if done.any() else None,
        "time_after_completion_s": (len(rows) - k) * run.dt if done.any() else None,
        "new_cells_after_completion_in_free_space": new_free,
        "new_cells_after_completion_in_walls_obstacles_or_outside": new_other,
        "before": cells[:k], "after": cells[k:],
    }


def _new_cells(run: ExplorationRun, seen: list[np.ndarray]) -> tuple[int | None, int | None]:
    """Cells observed after completion: (in the world's free space, elsewhere)."""
    if not seen:
        return None, None
    grid = run.backend.grid
    old = np.zeros(grid.shape, dtype=bool)
    rc = grid.world_to_cell(seen[0])
    old[rc[:, 0], rc[:, 1]] = True
    centres = grid.cell_to_world(np.argwhere(grid.observed_mask() & ~old))
    free = sum(run.world.is_free_pose(float(x), float(y), 0.0) for x, y in centres)
    return int(free), int(len(centres) - free)


def summary(cells: np.ndarray) -> dict[str, Any]:
    """Percentiles and the share of steps at or below each candidate floor."""
    if cells.size == 0:
        return {"steps": 0}
    return {
        "steps": int(cells.size),
        "mean_cells": float(cells.mean()),
        "percentiles_cells": {str(q): float(np.percentile(cells, q)) for q in PERCENTILES},
        "share_at_or_below": {str(f): float(np.mean(np.abs(cells) <= f)) for f in FLOORS_CELLS},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="full-ent")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--backend", default="gtsam")
    parser.add_argument("--complete", type=float, default=0.995)
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        help="config override of the runs, e.g. sim.lidar.noise=gaussian")
    parser.add_argument("--json", type=Path, default=Path("benchmarks/results/map_creep.json"))
    args = parser.parse_args()
    overrides = tuple(args.overrides)
    policy = load_policy(args.model)
    episodes = [episode(policy, s, args.backend, args.complete, overrides)
                for s in range(args.seeds)]
    before = summary(np.concatenate([e["before"] for e in episodes]))
    after = summary(np.concatenate([e["after"] for e in episodes]))
    for name, s in (("exploring", before), (f"complete (>= {args.complete})", after)):
        if not s["steps"]:
            print(f"{name}: no steps")
            continue
        pct = " ".join(f"p{q} {v:.1f}" for q, v in s["percentiles_cells"].items())
        share = " ".join(f"<={f}: {v:.3f}" for f, v in s["share_at_or_below"].items())
        print(f"{name}: {s['steps']} steps, mean {s['mean_cells']:.2f} cells/step; {pct}; "
              f"share of steps {share}")
    for e in episodes:
        print(f"seed {e['seed']}: {e['termination_reason']} after {e['steps']} steps; "
              f"complete at step {e['completion_step']}, "
              f"then {e['time_after_completion_s']} s; cells observed since: "
              f"{e['new_cells_after_completion_in_free_space']} in free space, "
              f"{e['new_cells_after_completion_in_walls_obstacles_or_outside']} in walls, "
              "obstacles or outside")
    write_json(args.json, {
        "benchmark": "map_creep", "model": args.model, "backend": args.backend,
        "overrides": list(overrides),
        "complete": args.complete, "exploring": before, "complete_map": after,
        "episodes": [{k: v for k, v in e.items() if k not in ("before", "after")}
                     for e in episodes],
    })


if __name__ == "__main__":
    main()

"""Are the generated worlds explorable? The frontier explorer on each family's test set.

Runs the frontier explorer (GTSAM SLAM backend, as ``pulslam evaluate`` does; the paper's
default configuration) from each world's first start pose on the 20 test-set worlds of
every family, one episode each, seed 0, and reports time, path length, completeness and
the termination reason. The bar: completeness ≥ 95 % on every world.

Results are appended to ``benchmarks/results/frontier_procgen.json`` world by world, so an
interrupted run resumes where it stopped (``--fresh`` starts over).

Usage: ``python benchmarks/frontier_procgen.py [--families rooms,house] [--max-time 2000]
[--backend gtsam] [--out FILE] [--fresh] [--merge OTHER.json …]`` (runs split over
processes by ``--families`` are joined with ``--merge``).
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np
from provenance import short_commit

from pulslam.atomic import write_json
from pulslam.sims.procgen import FAMILIES, SPLITS, generate

RESULTS = Path(__file__).parent / "results" / "frontier_procgen.json"
BAR = 0.95


def episode(family: str, seed: int, backend: str, max_time: float) -> dict[str, Any]:
    """One frontier episode in ``generated:<family>/<seed>``; its row of the table."""
    from pulslam.config import load_config
    from pulslam.evaluate import make_method_explorer
    from pulslam.explore.runner import run_episode
    from pulslam.run import ExplorationRun

    world = generate(family, seed)
    config = load_config(None, ())
    explorer = make_method_explorer("frontier", config, seed=0)
    run = ExplorationRun(world, backend, config, seed=0)
    run.reset(seed=0, start=world.start_poses[0].copy())
    result = run_episode(run, explorer, max_time=max_time)
    m = result.metrics
    return {
        "world": world.name, "family": family, "seed": seed,
        "free_area_m2": round(world.free_area, 2), "t_max_s": world.t_max,
        "time_s": float(m.time_s), "path_m": float(m.path_m),
        "completeness": float(m.completeness), "collisions": int(m.collisions),
        "termination_reason": result.termination_reason,
        "wall_seconds": round(float(result.wall_seconds), 1),
    }


def summary(rows: list[dict[str, Any]]) -> dict[str, dict[str, float]]:
    """Per family: worlds, min/mean completeness, mean time and path, worlds under the bar."""
    out = {}
    for family in FAMILIES:
        mine = [r for r in rows if r["family"] == family]
        if not mine:
            continue
        comp = np.array([r["completeness"] for r in mine])
        out[family] = {
            "worlds": len(mine),
            "completeness_min": float(comp.min()), "completeness_mean": float(comp.mean()),
            "time_s_mean": float(np.mean([r["time_s"] for r in mine])),
            "path_m_mean": float(np.mean([r["path_m"] for r in mine])),
            "free_area_m2_mean": float(np.mean([r["free_area_m2"] for r in mine])),
            "below_bar": int((comp < BAR).sum()),
        }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--families", default=",".join(FAMILIES))
    parser.add_argument("--backend", default="gtsam")
    parser.add_argument("--max-time", type=float, default=2000.0)
    parser.add_argument("--out", type=Path, default=RESULTS)
    parser.add_argument("--fresh", action="store_true")
    parser.add_argument("--merge", type=Path, nargs="*", default=[],
                        help="add the rows of other result files (runs split by family)")
    args = parser.parse_args()
    commit = short_commit()
    data: dict[str, Any] = {"rows": []}
    if args.out.is_file() and not args.fresh:
        data = json.loads(args.out.read_text())
    for other in args.merge:
        known = {r["world"] for r in data["rows"]}
        data["rows"] += [r for r in json.loads(other.read_text())["rows"]
                         if r["world"] not in known]
    done = {r["world"] for r in data["rows"]}
    data.update(backend=args.backend, max_time_s=args.max_time, method="frontier",
                split="test", commit=commit, date=time.strftime("%Y-%m-%d"),
                machine=platform.processor() or platform.machine())
    for family in [f for f in args.families.split(",") if f]:
        for seed in SPLITS["test"]:
            name = f"generated:{family}/{seed}"
            if name in done:
                continue
            row = episode(family, seed, args.backend, args.max_time)
            row["commit"] = commit
            data["rows"].append(row)
            data["summary"] = summary(data["rows"])
            write_json(args.out, data)
            print(f"{name:28s} {row['free_area_m2']:6.1f} m²  {row['time_s']:7.1f} s  "
                  f"{row['path_m']:6.1f} m  {row['completeness'] * 100:5.1f} %  "
                  f"{row['termination_reason']}", flush=True)
    data["summary"] = summary(data["rows"])
    write_json(args.out, data)
    for family, s in summary(data["rows"]).items():
        print(f"{family:10s} {s['worlds']:2d} worlds  completeness min "
              f"{s['completeness_min'] * 100:.1f} % mean {s['completeness_mean'] * 100:.1f} %  "
              f"time {s['time_s_mean']:.0f} s  path {s['path_m_mean']:.0f} m  "
              f"below {BAR:.0%}: {s['below_bar']}")


if __name__ == "__main__":
    main()

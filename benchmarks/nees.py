"""Is the SLAM covariance trustworthy? NEES of the 3-DoF pose on seeded frontier drives.

For every simulator step of a frontier-explorer drive (``--time`` simulated seconds, default
300; collisions do not end it), the normalised estimation error squared

    NEES_t = ξ_tᵀ Σ_t⁻¹ ξ_t,   ξ_t = est_t⁻¹ ⊕ true_t  (the error in the estimate's local
                                                      frame, the backends' covariance frame)

with ``Σ_t`` the backend's reported covariance. A consistent 3-DoF estimator has mean NEES 3
(χ²₃) and 5 % of its steps beyond 7.81 (the 95 % bound). The bar: mean in [1, 6] for the
``gtsam`` and ``odometry`` backends in every world. Worlds: env2, env3, env4 and two
generated ones (``generated:rooms/1``, ``generated:house/2``); seeds 0 and 1 (simulator and
explorer). Prints a table and writes JSON (``--json``).

Usage::

    python benchmarks/nees.py --json benchmarks/results/nees.json   # docs/slam.md
    python benchmarks/nees.py --worlds env2 --seeds 0 --time 60     # quick look
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np

from pulslam.atomic import write_json
from pulslam.config import load_config
from pulslam.explore.base import make_explorer
from pulslam.run import ExplorationRun
from pulslam.types import between

CHI2_95_3DOF = 7.814727903251178
"""95 % quantile of χ² with 3 degrees of freedom."""

WORLDS = ("env2", "env3", "env4", "generated:rooms/1", "generated:house/2")


def nees_of_drive(world: str, backend: str, seed: int, max_time: float,
                  overrides: tuple[str, ...] = ()) -> dict[str, Any]:
    """Drive ``world`` with the frontier explorer and return the NEES statistics."""
    config = load_config(None, overrides)
    run = ExplorationRun(world, backend, config, seed=seed)
    run.reset(seed=seed)
    explorer = make_explorer("frontier", config, seed=seed)
    explorer.reset(run)
    values: list[float] = []
    t0 = time.perf_counter()
    while run.time < max_time - 1e-9:
        cmd = explorer.command(run)
        if cmd is None:
            break
        report = run.step(float(cmd[0]), float(cmd[1]))
        est = report.estimate
        err = between(np.asarray(est.pose), np.asarray(report.true_pose))
        cov = np.asarray(est.covariance)
        values.append(float(err @ np.linalg.solve(cov, err)))
    v = np.asarray(values)
    return {
        "world": world, "backend": backend, "seed": seed, "steps": int(v.size),
        "sim_time_s": float(run.time), "mean_nees": float(v.mean()) if v.size else float("nan"),
        "median_nees": float(np.median(v)) if v.size else float("nan"),
        "beyond_95": float(np.mean(v > CHI2_95_3DOF)) if v.size else float("nan"),
        "ate_rmse_m": float(run.ate_rmse()), "wall_s": time.perf_counter() - t0,
    }


def main(argv: list[str] | None = None) -> None:
    """Command-line entry (see the module doc)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worlds", nargs="+", default=list(WORLDS))
    parser.add_argument("--backends", nargs="+", default=["gtsam", "odometry"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1])
    parser.add_argument("--time", type=float, default=300.0, help="simulated s per drive")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        help="config override key=value (repeatable)")
    args = parser.parse_args(argv)
    rows = []
    print(f"{'world':<20} {'backend':<9} {'seed':>4} {'steps':>6} {'mean':>7} {'median':>7} "
          f"{'>7.81':>6} {'ATE m':>7}")
    for world in args.worlds:
        for backend in args.backends:
            for seed in args.seeds:
                r = nees_of_drive(world, backend, seed, args.time, tuple(args.overrides))
                rows.append(r)
                print(f"{world:<20} {backend:<9} {seed:>4} {r['steps']:>6} "
                      f"{r['mean_nees']:>7.2f} {r['median_nees']:>7.2f} "
                      f"{100 * r['beyond_95']:>5.1f}% {r['ate_rmse_m']:>7.3f}", flush=True)
    summary: dict[str, Any] = {}
    for world in args.worlds:
        for backend in args.backends:
            means = [r["mean_nees"] for r in rows if r["world"] == world
                     and r["backend"] == backend]
            summary[f"{world}|{backend}"] = {"mean_nees": float(np.mean(means)),
                                             "in_bar": bool(1.0 <= np.mean(means) <= 6.0)}
    if args.json is not None:
        write_json(args.json, {"time_s": args.time, "seeds": args.seeds,
                               "overrides": args.overrides, "runs": rows,
                               "per_world_backend": summary})


if __name__ == "__main__":
    main()

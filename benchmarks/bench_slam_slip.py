"""Wheel-slip bursts: does scan matching save the estimate when odometry lies?

The simulator's slip fault (``sim.robot.slip``): a burst starts with ``--probability`` per
step and lasts ``--burst`` steps, during which the robot moves only ``1 − --factor`` of its
command while the encoders report all of it — an odometry error the odometry covariance does
not cover. One scripted drive per world and seed (:class:`pulslam.sims.drive.ReactiveDriver`,
recorded once, so every backend sees the same scans and odometry) is run through the
``gtsam`` and ``odometry`` backends. Reported per drive: ATE RMSE of each (poses paired by
step, no alignment: both start at the true pose), their ratio (bar: ``gtsam`` ≤ half of
``odometry``), and the keyframes whose scan match the odometry gate rejected
(``matcher_diverged``). Prints a table and writes JSON (``--json``).

Usage::

    python benchmarks/bench_slam_slip.py --json benchmarks/results/bench_slam_slip.json
    python benchmarks/bench_slam_slip.py --worlds env2 --seeds 0 --steps 1000
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np
from provenance import short_commit

from pulslam.atomic import write_json
from pulslam.sims import SimStep
from pulslam.sims.config import SimConfig, SlipConfig
from pulslam.sims.drive import scripted_drive
from pulslam.slam.base import make_backend
from pulslam.slam.config import SlamConfig


def slip_drive(world: str, steps: int, seed: int,
               slip: SlipConfig) -> tuple[SimStep, list[SimStep]]:
    """``(reset step, steps)`` of a reactive drive in ``world`` with slip bursts ``slip``."""
    base = SimConfig()
    config = base.model_copy(update={"robot": base.robot.model_copy(update={"slip": slip})})
    return scripted_drive(world, steps, seed, config)


def run_backend(name: str, start: SimStep, steps: list[SimStep]) -> dict[str, Any]:
    """ATE (no alignment), rejected matches and CPU time of backend ``name`` on a drive."""
    slam = make_backend(name, SlamConfig())
    slam.reset(start.true_pose)
    errors = np.empty(len(steps))
    diverged = 0
    c0 = time.process_time()
    for k, st in enumerate(steps):
        est = slam.update(st.scan, st.odometry)
        diverged += int(est.status == "matcher_diverged")
        errors[k] = float(np.hypot(*(np.asarray(est.pose[:2]) - st.true_pose[:2])))
    cpu = time.process_time() - c0
    return {"ate_m": float(np.sqrt(np.mean(errors**2))), "final_error_m": float(errors[-1]),
            "matcher_diverged": diverged, "cpu_s": cpu}


def main(argv: list[str] | None = None) -> None:
    """Command-line entry (see the module doc)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worlds", nargs="+", default=["env2", "env3", "env4"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--probability", type=float, default=0.02,
                        help="chance per step that a slip burst starts")
    parser.add_argument("--burst", type=int, default=10, help="steps per burst")
    parser.add_argument("--factor", type=float, default=0.5,
                        help="fraction of the motion lost while slipping")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    slip = SlipConfig(probability=args.probability, steps=args.burst, factor=args.factor)
    print(f"{'world':<8} {'seed':>4} {'gtsam ATE':>10} {'odom ATE':>9} {'ratio':>6} "
          f"{'rejected':>8} {'gtsam cpu s':>11} bar")
    rows = []
    for world in args.worlds:
        for seed in args.seeds:
            start, steps = slip_drive(world, args.steps, seed, slip)
            g = run_backend("gtsam", start, steps)
            o = run_backend("odometry", start, steps)
            ratio = g["ate_m"] / o["ate_m"] if o["ate_m"] > 0 else float("inf")
            rows.append({"world": world, "seed": seed, "steps": args.steps, "gtsam": g,
                         "odometry": o, "ratio": ratio, "meets_bar": bool(ratio <= 0.5)})
            print(f"{world:<8} {seed:>4} {g['ate_m']:>10.3f} {o['ate_m']:>9.3f} {ratio:>6.3f} "
                  f"{g['matcher_diverged']:>8} {g['cpu_s']:>11.1f} "
                  f"{'yes' if ratio <= 0.5 else 'no'}", flush=True)
    if args.json is not None:
        write_json(args.json, {"commit": short_commit(), "slip": slip.model_dump(),
                               "steps": args.steps, "runs": rows})


if __name__ == "__main__":
    main()

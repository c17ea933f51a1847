"""Simulator speed: ``Simulator.step`` with a 360-beam lidar, single thread.

Drives a simple reactive wanderer (forward at 0.2 m/s, turn away when the front is close or
after a collision) through each world and reports steps/s of ``Simulator.step`` alone (the
controller's time is excluded) and of the raycast alone. Times are the process's CPU time
(``time.process_time``), so other jobs on a shared machine do not inflate them; the
wall-clock rate is reported beside it. Prints a table and writes
``benchmarks/results/bench_sim.json``.

Usage: ``python benchmarks/bench_sim.py [--steps N] [--worlds env4,env1] [--out FILE]``.
Goal: ≥ 20,000 steps/s in env4 (minimum 10,000).
"""

from __future__ import annotations

import argparse
import math
import platform
import time
from pathlib import Path

import numpy as np

from pulslam.atomic import write_json
from pulslam.sims import Simulator, load_world
from pulslam.sims.lidar import simulate_scan


def wander(world_name: str, steps: int, seed: int = 0) -> dict[str, float]:
    """Time ``steps`` simulator steps of a reactive wanderer in ``world_name``."""
    world = load_world(world_name)
    sim = Simulator(world, seed=seed)
    rng = np.random.default_rng(seed)
    out = sim.reset()
    for _ in range(50):  # compile and warm caches outside the timing
        out = sim.step(0.2, 0.3)
    out = sim.reset()
    turning = 0
    omega = 0.0
    stepping = 0.0
    wall = 0.0
    collisions = 0
    front = np.r_[0:20, 340:360]
    for _ in range(steps):
        r = out.scan.ranges[front]
        close = bool(np.nanmin(np.where(np.isnan(r), 0.0, r)) < 0.45)
        if turning == 0 and (out.collided or close):
            turning = int(rng.integers(5, 20))
            omega = 1.0 if rng.random() < 0.5 else -1.0
        if turning > 0:
            v, w = 0.0, omega
            turning -= 1
        else:
            v, w = 0.2, float(rng.normal(0.0, 0.2))
        c0 = time.process_time()
        t0 = time.perf_counter()
        out = sim.step(v, w)
        wall += time.perf_counter() - t0
        stepping += time.process_time() - c0
        collisions += out.collided

    # raycast + noise kernel alone, at the poses of a second short run
    lidar = sim.lidar
    buf = np.empty(lidar.n_beams)
    normals = np.zeros(lidar.n_beams)
    pose = sim.pose
    n_scan = max(steps // 4, 1)
    t0 = time.process_time()
    for _ in range(n_scan):
        simulate_scan(world.clearance, float(world.origin[0]), float(world.origin[1]),
                      world.resolution, pose[0], pose[1], pose[2], lidar.cos_beam, lidar.sin_beam,
                      lidar.range_min, lidar.range_max, 0, 0.0, 0.0, 0.0, 0.0, normals,
                      math.nan, buf)
    scan_s = (time.process_time() - t0) / n_scan
    return {
        "world": world_name,
        "beams": lidar.n_beams,
        "steps": steps,
        "steps_per_s": steps / stepping,
        "us_per_step": 1e6 * stepping / steps,
        "steps_per_s_wall": steps / wall,
        "us_per_scan_at_last_pose": 1e6 * scan_s,
        "collisions": collisions,
        "free_area_m2": world.free_area,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--worlds", default="env4,env1,lab,tb3_house")
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).parent / "results" / "bench_sim.json")
    args = parser.parse_args()
    rows = [wander(name, args.steps) for name in args.worlds.split(",") if name]
    print(f"{'world':<10} {'beams':>5} {'steps':>7} {'steps/s':>9} {'µs/step':>8} "
          f"{'wall st/s':>9} {'µs/scan':>8} {'collisions':>10}")
    for r in rows:
        print(f"{r['world']:<10} {r['beams']:>5} {r['steps']:>7} {r['steps_per_s']:>9.0f} "
              f"{r['us_per_step']:>8.1f} {r['steps_per_s_wall']:>9.0f} "
              f"{r['us_per_scan_at_last_pose']:>8.1f} {r['collisions']:>10}")
    write_json(args.out, {"benchmark": "bench_sim", "python": platform.python_version(),
                          "machine": platform.machine(), "results": rows})
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

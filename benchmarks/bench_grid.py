"""Occupancy-grid speed: one ``OccupancyGrid.integrate`` of a 360-beam lidar scan.

Scans come from the simulator driving in a built-in world (env4 by default, 3.5 m lidar), plus
the worst case of open space (all 360 beams without a return, every one crossing 70 cells).
Reports mean / p50 / p99 per scan and the kernel alone, prints a table and writes JSON.

    python benchmarks/bench_grid.py [--world env4] [--scans 2000] [--json PATH]

writes ``benchmarks/results/bench_grid.json`` by default.

Goal (issue 3): about 0.1 ms per scan, so that the environment reaches 1,000 steps/s.
"""

from __future__ import annotations

import os

# single thread: must be set before numpy / numba load their thread pools
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from pulslam.atomic import write_json  # noqa: E402
from pulslam.sims import Simulator, load_world  # noqa: E402
from pulslam.slam.config import GridConfig  # noqa: E402
from pulslam.slam.grid import OccupancyGrid  # noqa: E402
from pulslam.types import Scan  # noqa: E402


def drive(world: str, n: int, seed: int) -> tuple[list[Scan], list[np.ndarray]]:
    """Scans and true poses of a seeded random drive (turn away after a collision)."""
    sim = Simulator(load_world(world), seed=seed)
    rng = np.random.default_rng(seed)
    step = sim.reset()
    scans, poses = [step.scan], [step.true_pose]
    omega = 0.0
    while len(scans) < n:
        if step.collided or rng.random() < 0.05:
            omega = float(rng.choice([-0.8, 0.0, 0.8]))
        step = sim.step(0.0 if step.collided else 0.2, omega)
        scans.append(step.scan)
        poses.append(step.true_pose)
    return scans, poses


def time_scans(grid: OccupancyGrid, scans: list[Scan], poses: list[np.ndarray]) -> np.ndarray:
    """Per-scan wall time of ``integrate``, ms."""
    out = np.empty(len(scans))
    for k, (scan, pose) in enumerate(zip(scans, poses, strict=True)):
        t0 = time.perf_counter()
        grid.integrate(scan, pose)
        out[k] = 1e3 * (time.perf_counter() - t0)
    return out


def summary(name: str, ms: np.ndarray, cells: float) -> dict[str, float | str]:
    return {
        "case": name,
        "scans": int(ms.size),
        "mean_ms": float(ms.mean()),
        "p50_ms": float(np.percentile(ms, 50)),
        "p99_ms": float(np.percentile(ms, 99)),
        "known_m2": cells,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--world", default="env4")
    parser.add_argument("--scans", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--json", type=Path, default=Path(__file__).parent / "results" / "bench_grid.json"
    )
    args = parser.parse_args()

    scans, poses = drive(args.world, args.scans, args.seed)
    warm = OccupancyGrid.from_config(GridConfig(), poses[0][:2])
    time_scans(warm, scans[:50], poses[:50])  # JIT compile / load the numba cache

    rows = []
    grid = OccupancyGrid.from_config(GridConfig(), poses[0][:2])
    rows.append(summary(f"{args.world} drive", time_scans(grid, scans, poses), grid.known_area))
    open_scan = Scan(np.full(360, np.inf), scans[0].angles)
    grid = OccupancyGrid.from_config(GridConfig(), (0.0, 0.0))
    ms = time_scans(grid, [open_scan] * 2000, [np.array([0.0, 0.0, 0.01 * k]) for k in range(2000)])
    rows.append(summary("open space (no returns)", ms, grid.known_area))
    # Growth cost: a drive away from a small grid (rare, O(grid) copies).
    grid = OccupancyGrid(0.05, (-1.0, -1.0), (40, 40))
    far = [np.array([0.05 * k, 0.0, 0.0]) for k in range(2000)]
    ms = time_scans(grid, [open_scan] * 2000, far)
    rows.append(summary("open space, growing grid", ms, grid.known_area))

    print(f"{'case':<28} {'scans':>6} {'mean ms':>8} {'p50 ms':>8} {'p99 ms':>8} {'known m²':>9}")
    for r in rows:
        print(
            f"{r['case']:<28} {r['scans']:>6} {r['mean_ms']:>8.4f} {r['p50_ms']:>8.4f} "
            f"{r['p99_ms']:>8.4f} {r['known_m2']:>9.1f}"
        )
    write_json(
        args.json,
        {"benchmark": "bench_grid", "world": args.world, "seed": args.seed, "results": rows},
    )


if __name__ == "__main__":
    main()

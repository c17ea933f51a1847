"""Generation speed of the procedural worlds: milliseconds per world, per family.

Two measurements per family, single thread, each world generated from scratch (no cache):

* **default**: ``generate(family, seed)`` for train seeds ``0 … N−1`` at the default
  parameters (free area 40–200 m²); reported for all of them and for the worlds whose free
  area came out at 150 ± 15 m²;
* **150 m²**: ``generate(family, seed, area=(140, 160))``, a 150 m² world on request (a
  plan that misses the narrow range is redrawn, and those attempts count).

Times are the process's CPU time (``time.process_time``), so other jobs on a shared machine
inflate them little; wall-clock medians are reported beside them. Prints a table and writes
``benchmarks/results/bench_procgen.json``. Goal: ≤ 50 ms per 150 m² world.

Usage: ``python benchmarks/bench_procgen.py [--n 60] [--resolution M] [--out FILE]``
(``--resolution 0.02``, the hand-made worlds' cell size, gives
``benchmarks/results/bench_procgen_res0.02.json``).
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np
from provenance import short_commit

from pulslam.atomic import write_json
from pulslam.sims.procgen import FAMILIES, build

RESULTS = Path(__file__).parent / "results" / "bench_procgen.json"
GOAL_MS = 50.0


def timed(family: str, seed: int, **params: Any) -> tuple[float, float, float, int]:
    """``(cpu ms, wall ms, free area m², attempts)`` of one generation."""
    c0, t0 = time.process_time(), time.perf_counter()
    g = build(family, seed, **params)
    return ((time.process_time() - c0) * 1e3, (time.perf_counter() - t0) * 1e3,
            g.world.free_area, g.attempts)


def stats(cpu: list[float], wall: list[float]) -> dict[str, float]:
    c = np.asarray(cpu)
    return {"worlds": int(c.size), "cpu_ms_median": float(np.median(c)) if c.size else 0.0,
            "cpu_ms_p90": float(np.percentile(c, 90)) if c.size else 0.0,
            "cpu_ms_max": float(c.max()) if c.size else 0.0,
            "wall_ms_median": float(np.median(wall)) if wall else 0.0}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=60, help="worlds per family and measure")
    parser.add_argument("--out", type=Path, default=RESULTS)
    parser.add_argument("--resolution", type=float, default=None,
                        help="cell size, m (default: the generator's)")
    args = parser.parse_args()
    extra = {} if args.resolution is None else {"resolution": args.resolution}
    for family in FAMILIES:  # warm imports and caches outside the timing
        build(family, 0, **extra)
    results: dict[str, Any] = {}
    for family in FAMILIES:
        rows = [timed(family, s, **extra) for s in range(args.n)]
        near = [r for r in rows if 135.0 <= r[2] <= 165.0]
        asked = [timed(family, s, area=(140.0, 160.0), **extra) for s in range(args.n)]
        results[family] = {
            "default": stats([r[0] for r in rows], [r[1] for r in rows]),
            "default_150": stats([r[0] for r in near], [r[1] for r in near]),
            "area_140_160": stats([r[0] for r in asked], [r[1] for r in asked]),
            "attempts_mean_default": float(np.mean([r[3] for r in rows])),
            "attempts_mean_140_160": float(np.mean([r[3] for r in asked])),
            "free_area_mean": float(np.mean([r[2] for r in rows])),
        }
    commit = short_commit()
    data = {"date": time.strftime("%Y-%m-%d"), "commit": commit, "n": args.n,
            "resolution": args.resolution or build(FAMILIES[0], 0).world.resolution,
            "machine": platform.processor() or platform.machine(),
            "load_average": list(os.getloadavg()), "goal_ms": GOAL_MS, "families": results}
    write_json(args.out, data)
    print(f"{'family':10s} {'measure':14s} {'worlds':>6s} {'cpu ms median':>14s} "
          f"{'p90':>7s} {'max':>7s} {'wall median':>12s} {'attempts':>9s}")
    for family, r in results.items():
        for key, label, att in (("default", "40-200 m²", r["attempts_mean_default"]),
                                ("default_150", "150±15 m²", r["attempts_mean_default"]),
                                ("area_140_160", "area=140-160", r["attempts_mean_140_160"])):
            s = r[key]
            print(f"{family:10s} {label:14s} {s['worlds']:6d} {s['cpu_ms_median']:14.1f} "
                  f"{s['cpu_ms_p90']:7.1f} {s['cpu_ms_max']:7.1f} {s['wall_ms_median']:12.1f} "
                  f"{att:9.2f}")
    print(f"load average during the run: {data['load_average']}; goal ≤ {GOAL_MS:g} ms")


if __name__ == "__main__":
    main()

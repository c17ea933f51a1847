"""Planning cost per decision on a 20 m × 20 m map at 0.05 m (400 × 400 cells).

The map: an office-like floor (outer walls, a 4 × 4 m grid of rooms with 1 m doors, boxes),
known free/occupied in the left 60 % and unknown beyond x = 12 m, plus 0.5 % speckle noise
(unknown cells inside the known part). The robot is at (5, 10). One *decision* is what an
explorer does at each replan (1 Hz): build the inflated costmap, Dijkstra from the robot,
then for ``frontier`` WFD + goal cells + cost + path smoothing, for ``rrt`` mean-shift filter
+ information gain + revenue + path smoothing (with the detections a few seconds of tree
growth produced). RRT tree growth runs every step (5 Hz) and is timed separately.

Prints a table and writes ``bench_planning.json`` (``--out``). Bar: ≤ 20 ms per decision.

    python benchmarks/bench_planning.py [--repeats 30] [--out bench_planning.json]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from pulslam.explore.frontier import FrontierExplorer
from pulslam.explore.planning import build_costmap, dijkstra_field
from pulslam.explore.rrt import RRTExplorer

RES = 0.05


def office_map(seed: int = 0) -> np.ndarray:
    """``(400, 400) int8`` partially explored office floor (see the module docstring)."""
    n = round(20.0 / RES)
    occ = np.zeros((n, n), dtype=bool)
    t = 2  # 10 cm walls
    occ[:t, :] = occ[-t:, :] = occ[:, :t] = occ[:, -t:] = True
    for k in range(1, 5):
        line = k * 80
        occ[line : line + t, :] = True
        occ[:, line : line + t] = True
    for k in range(5):  # doors
        for j in range(1, 5):
            a = k * 80 + 30
            occ[j * 80 : j * 80 + t, a : a + 20] = False
            occ[a : a + 20, j * 80 : j * 80 + t] = False
    rng = np.random.default_rng(seed)
    for _ in range(25):
        r, c = rng.integers(10, n - 30, size=2)
        occ[r : r + rng.integers(6, 20), c : c + rng.integers(6, 20)] = True
    state = np.where(occ, 100, 0).astype(np.int8)
    state[:, int(12.0 / RES) :] = -1
    speckle = rng.random((n, n)) < 0.005
    state[speckle & (state == 0)] = -1
    return state


def _time(fn, repeats: int) -> tuple[list[float], list[float]]:  # type: ignore[no-untyped-def]
    """Wall-clock and process-CPU milliseconds of ``repeats`` calls (CPU time is what a
    decision costs when other processes share the cores)."""
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append((time.perf_counter() - t0) * 1e3)
        cpu.append((time.process_time() - c0) * 1e3)
    return wall, cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--out", type=Path, default=Path("bench_planning.json"))
    args = ap.parse_args()
    state = office_map()
    origin = np.zeros(2)
    pose = np.array([5.0, 10.0, 0.0])

    frontier = FrontierExplorer()
    rrt = RRTExplorer(seed=0)
    rrt.global_nodes[0] = pose[:2]
    rrt.local_nodes[0] = pose[:2]

    def grow_step() -> None:
        rrt.grow(state, RES, origin, pose, 20)  # 100 Hz × 0.2 s per tree

    def frontier_decision() -> None:
        frontier.goal = None
        assert frontier.decide_on(state, RES, origin, pose, 0.0) == "ok"

    def rrt_decision() -> None:
        rrt.goal = None
        saved = list(rrt.detections)
        outcome = rrt.decide_on(state, RES, origin, pose, 0.0)
        rrt.detections = saved
        assert outcome == "ok", outcome

    infl = frontier.inflation_radius

    def costmap_only() -> None:
        build_costmap(state, RES, origin, infl)

    cm = build_costmap(state, RES, origin, infl)

    def dijkstra_only() -> None:
        dijkstra_field(cm, cm.world_to_cell(pose[:2]))

    # Warm up (numba compilation), and give the RRT ~5 s of detections.
    frontier_decision()
    for _ in range(25):
        grow_step()
    rrt.centroids = np.zeros((0, 2))
    rrt_decision()
    rows = {
        "costmap (inflation)": _time(costmap_only, args.repeats),
        "dijkstra (all cells)": _time(dijkstra_only, args.repeats),
        "frontier decision": _time(frontier_decision, args.repeats),
        "rrt decision": _time(rrt_decision, args.repeats),
        "rrt growth per step (2 × 20 it.)": _time(grow_step, args.repeats),
    }
    print(f"map {state.shape[1]}×{state.shape[0]} cells at {RES} m "
          f"({state.shape[1] * RES:.0f} m × {state.shape[0] * RES:.0f} m), "
          f"{args.repeats} repeats, {len(rrt.detections)} RRT detections queued, "
          f"{rrt.n_global} global nodes")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"load average {load:.2f} on {os.cpu_count()} cores")
    print(f"{'stage':34s} {'wall median':>11s} {'wall p95':>9s} {'cpu median':>10s} "
          f"{'cpu p95':>8s}  (ms)")
    result = {}
    for name, (wall, cpu) in rows.items():
        w, c = np.asarray(wall), np.asarray(cpu)
        result[name] = {
            "wall_median_ms": float(np.median(w)), "wall_p95_ms": float(np.percentile(w, 95)),
            "cpu_median_ms": float(np.median(c)), "cpu_p95_ms": float(np.percentile(c, 95)),
        }
        print(f"{name:34s} {np.median(w):11.2f} {np.percentile(w, 95):9.2f} "
              f"{np.median(c):10.2f} {np.percentile(c, 95):8.2f}")
    bar = 20.0
    decisions = ("frontier decision", "rrt decision")
    ok_wall = all(result[k]["wall_median_ms"] <= bar for k in decisions)
    ok_cpu = all(result[k]["cpu_median_ms"] <= bar for k in decisions)
    print(f"bar: decision ≤ {bar} ms (median): wall {'met' if ok_wall else 'NOT met'}, "
          f"cpu {'met' if ok_cpu else 'NOT met'}")
    ok = ok_wall
    args.out.write_text(json.dumps({
        "map_cells": list(state.shape), "resolution": RES, "repeats": args.repeats,
        "load_average": load, "bar_ms": bar, "bar_met_wall": ok, "bar_met_cpu": ok_cpu,
        "stages": result}, indent=2) + "\n")


if __name__ == "__main__":
    main()

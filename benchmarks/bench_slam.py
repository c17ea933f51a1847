"""Benchmark of the SLAM backends' ``update`` cost (and accuracy) in env4.

Part 1 — a scripted drive (:class:`pulslam.sims.drive.ReactiveDriver`, simulator seed 0) of
``--steps`` steps in env4 (360 beams, default config, keyframing on): mean and p99 time of one
``update`` for ``gtsam`` and for ``odometry`` (whose cost is the occupancy-grid integration
every backend shares), keyframes, loop closures and ATE RMSE.

Part 2 — scaling with the length of the drive: the same drive continued for ``--long-steps``
steps (default 65,000: the travel that would make about 10,000 keyframes without keyframe
re-use) with the default config; reported: the mean per-step cost while the graph had about
100 keyframes and over the last 2,000 steps. Keyframe re-use keeps the graph to the explored
area, so the cost should stay flat.

Part 3 — the scaling bar: long drives through a large generated world
(:func:`pulslam.sims.drive.city_world`, 16 × 16 irregular blocks, 2 m streets, about
130 m × 130 m) with the default config (:class:`~pulslam.sims.drive.RouteDriver` on the true
pose), each until the graph holds ``--city-keyframes`` (10,000) nodes. Keyframe re-use cannot
bound these graphs: the drives keep reaching new places. Two routes
(:func:`~pulslam.sims.drive.city_route`): ``blocks`` goes around each block in turn, closing a
loop every block as an explorer would; ``serpentine`` drives every east–west street first
(2 km without a loop, metres of drift) and closes all loops at once on the north–south pass,
the worst case. Reported: the mean per-step cost while the graph had 100, 1,000, 3,000,
5,000 … keyframes (± 100) and the ratio of the last window to the first, as medians over
``--city-repeats`` (3) runs of the same deterministic drive.

Part 4 — the same env4 drive with keyframe re-use off (default keyframe thresholds, about one
keyframe per 6.6 steps) until the graph holds ``--stress-keyframes`` nodes (default 0 = skip):
every keyframe is a node, so iSAM2 works on the dense loop-closure mesh of a small area
revisited thousands of times, a graph no real deployment builds.

Times are CPU time of this process (``time.process_time``) and wall time
(``time.perf_counter``); on a loaded machine the wall time is inflated, the CPU time much
less. Prints a table; writes JSON only with ``--json``.

Usage::

    python benchmarks/bench_slam.py --json benchmarks/results/bench_slam.json  # docs/slam.md
    python benchmarks/bench_slam.py --steps 500 --long-steps 5000 --city-keyframes 2000
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from pulslam.atomic import write_json
from pulslam.sims import SimStep
from pulslam.sims.drive import RouteDriver, city_route, city_world, scripted_drive
from pulslam.slam.base import make_backend
from pulslam.slam.config import SlamConfig


def drive(steps: int, seed: int = 0) -> tuple[SimStep, list[SimStep]]:
    """The scripted env4 drive: reset step and ``steps`` simulator steps."""
    return scripted_drive("env4", steps, seed)


def time_backend(name: str, start: SimStep, steps: list[SimStep],
                 config: SlamConfig | None = None) -> dict[str, Any]:
    """Per-update CPU and wall times (ms) and accuracy of backend ``name`` on a drive."""
    backend = make_backend(name, config)
    backend.reset(start.true_pose)
    cpu, wall, kf_count = [], [], []
    est = None
    for st in steps:
        c0, w0 = time.process_time(), time.perf_counter()
        est = backend.update(st.scan, st.odometry, true_pose=st.true_pose)
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
        kf_count.append(getattr(backend, "n_keyframes", est.keyframe_id + 1))
    truth = np.array([start.true_pose] + [st.true_pose for st in steps])
    traj = backend.trajectory()
    ate = float(np.sqrt(np.mean(np.sum((traj[:, :2] - truth[:, :2]) ** 2, axis=1))))
    c, w = np.array(cpu) * 1e3, np.array(wall) * 1e3
    return {
        "backend": name,
        "steps": len(steps),
        "cpu_mean_ms": float(c.mean()),
        "cpu_p99_ms": float(np.percentile(c, 99)),
        "wall_mean_ms": float(w.mean()),
        "wall_p99_ms": float(np.percentile(w, 99)),
        "keyframes": int(kf_count[-1]) if kf_count else 0,
        "loop_closures": int(est.loop_closures) if est is not None else 0,
        "ate_rmse_m": ate,
        "_cpu": c,
        "_kf": np.array(kf_count),
    }


def _window_means(res: dict[str, Any], n_big: int) -> tuple[float, float]:
    kf, cpu = res["_kf"], res["_cpu"]
    lo = (kf >= 50) & (kf <= 150)
    hi = (kf >= n_big - 100) & (kf <= n_big + 100)
    return float(cpu[lo].mean()), float(cpu[hi].mean()) if np.any(hi) else float("nan")


def long_drive(steps: int, seed: int = 0) -> dict[str, Any]:
    """Default config over a long drive: cost near 100 keyframes vs the last 2,000 steps."""
    start, drive_steps = drive(steps, seed)
    res = time_backend("gtsam", start, drive_steps)
    kf, cpu = res["_kf"], res["_cpu"]
    lo = (kf >= 50) & (kf <= 150)
    return {
        "steps": steps,
        "keyframes": int(kf.max()),
        "cpu_ms_at_100_keyframes": float(cpu[lo].mean()),
        "cpu_ms_last_2000_steps": float(cpu[-2000:].mean()),
        "ratio": float(cpu[-2000:].mean() / cpu[lo].mean()),
        "loop_closures": res["loop_closures"],
        "ate_rmse_m": res["ate_rmse_m"],
    }


def _keyframe_windows(kf: np.ndarray, cpu: np.ndarray, n_max: int) -> dict[str, float]:
    """Mean per-step CPU ms while the graph had n ± 100 keyframes, n = 100, 1,000, …"""
    out = {}
    for n in sorted({100, 1000, 3000, n_max} | set(range(0, n_max + 1, 2000))):
        sel = (kf >= n - 100) & (kf <= n + 100)
        if n >= 100 and np.any(sel):
            out[str(n)] = float(cpu[sel].mean())
    return out


def city_drive(n_keyframes: int, order: str, blocks: int = 16, seed: int = 0) -> dict[str, Any]:
    """Default config, the city route ``order`` until the graph holds ``n_keyframes`` nodes."""
    from pulslam.sims import Simulator

    sim = Simulator(city_world(blocks, seed=seed), seed=seed)
    st = sim.reset()
    driver = RouteDriver(city_route(blocks, seed=seed, order=order))
    backend = make_backend("gtsam")
    backend.reset(st.true_pose)
    cpu, kf, err = [], [], []
    collisions, degraded, est = 0, 0, None
    while not driver.done and backend.n_keyframes < n_keyframes:
        st = sim.step(*driver.command(st.true_pose))
        collisions += st.collided
        c0 = time.process_time()
        est = backend.update(st.scan, st.odometry, true_pose=st.true_pose)
        cpu.append(time.process_time() - c0)
        degraded += est.degraded
        kf.append(backend.n_keyframes)
        err.append(float(np.hypot(*(est.pose[:2] - st.true_pose[:2]))))
    c, k = np.array(cpu) * 1e3, np.array(kf)
    windows = _keyframe_windows(k, c, n_keyframes)
    first, last = windows.get("100", float("nan")), windows.get(str(n_keyframes), float("nan"))
    traj = backend.trajectory()
    return {
        "world": f"city{blocks}",
        "route": order,
        "steps": len(c),
        "keyframes_reached": int(k.max()) if len(k) else 0,
        "cpu_ms_per_step_at_keyframes": windows,
        "cpu_ms_mean": float(c.mean()),
        "cpu_ms_p99": float(np.percentile(c, 99)),
        "ratio": last / first,
        "loop_closures": int(est.loop_closures) if est is not None else 0,
        "degraded_updates": int(degraded),
        "final_position_error_m": err[-1] if err else float("nan"),
        "max_position_error_m": max(err) if err else float("nan"),
        "collisions": int(collisions),
        "trajectory_rows": len(traj),
    }


def repeated_city_drive(n_keyframes: int, order: str, repeats: int) -> dict[str, Any]:
    """:func:`city_drive` ``repeats`` times (the same deterministic drive): median timings.

    The drive and its SLAM are identical in every run, only the timings differ, so the
    medians measure the code rather than the moment's load on a shared machine.
    """
    runs = [city_drive(n_keyframes, order) for _ in range(max(1, repeats))]
    first = runs[0]
    windows = {k: float(np.median([r["cpu_ms_per_step_at_keyframes"][k] for r in runs]))
               for k in first["cpu_ms_per_step_at_keyframes"]}
    keys = list(windows)
    return dict(
        first,
        repeats=len(runs),
        cpu_ms_per_step_at_keyframes=windows,
        cpu_ms_per_step_at_keyframes_runs=[r["cpu_ms_per_step_at_keyframes"] for r in runs],
        cpu_ms_mean=float(np.median([r["cpu_ms_mean"] for r in runs])),
        cpu_ms_p99=float(np.median([r["cpu_ms_p99"] for r in runs])),
        ratio=windows[keys[-1]] / windows[keys[0]],
        ratio_runs=[r["ratio"] for r in runs],
    )


def stress(n_keyframes: int, seed: int = 0) -> dict[str, Any]:
    """Keyframe re-use off, default thresholds: drive until ``n_keyframes`` graph nodes."""
    cfg = SlamConfig()
    cfg = cfg.model_copy(update={"pose_graph": cfg.pose_graph.model_copy(
        update={"reuse_keyframes": False})})
    # About 6.6 steps per keyframe in env4; a margin so the last window is complete.
    start, steps = drive(int(n_keyframes * 7.0) + 1000, seed)
    res = time_backend("gtsam", start, steps, cfg)
    kf, cpu = res["_kf"], res["_cpu"]
    windows = _keyframe_windows(kf, cpu, n_keyframes)
    at_100 = windows.get("100", float("nan"))
    at_n = windows.get(str(n_keyframes), float("nan"))
    return {
        "steps": len(steps),
        "keyframes_reached": int(kf.max()),
        "cpu_ms_per_step_at_keyframes": windows,
        "cpu_ms_at_100": at_100,
        f"cpu_ms_at_{n_keyframes}": at_n,
        "ratio": at_n / at_100,
        "loop_closures": res["loop_closures"],
        "ate_rmse_m": res["ate_rmse_m"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--long-steps", type=int, default=65_000,
                        help="long drive (≈ 10,000 keyframes' worth of travel without re-use)")
    parser.add_argument("--city-keyframes", type=int, default=10_000,
                        help="graph nodes of the large-world drives (0 = skip)")
    parser.add_argument("--city-routes", default="blocks,serpentine",
                        help="comma-separated routes of the large-world drives")
    parser.add_argument("--city-repeats", type=int, default=3,
                        help="runs of each large-world drive; windows and ratio are medians "
                        "(one run's windows vary by ±30 %% on this shared VM)")
    parser.add_argument("--stress-keyframes", type=int, default=0,
                        help="graph nodes of the env4 re-use-off run (0 = skip)")
    # No default file: a partial run (e.g. --long-steps 0) must not replace the committed
    # full result.
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()

    start, steps = drive(args.steps)
    rows = [time_backend(name, start, steps) for name in ("odometry", "gtsam")]
    print(f"env4, {args.steps} steps, load average {os.getloadavg()[0]:.1f}")
    print(f"{'backend':10s} {'cpu mean':>9s} {'cpu p99':>8s} {'wall mean':>10s} "
          f"{'wall p99':>9s} {'kf':>5s} {'loops':>6s} {'ATE m':>7s}")
    for r in rows:
        print(f"{r['backend']:10s} {r['cpu_mean_ms']:9.3f} {r['cpu_p99_ms']:8.2f} "
              f"{r['wall_mean_ms']:10.3f} {r['wall_p99_ms']:9.2f} {r['keyframes']:5d} "
              f"{r['loop_closures']:6d} {r['ate_rmse_m']:7.4f}")
    slam_only = rows[1]["cpu_mean_ms"] - rows[0]["cpu_mean_ms"]
    print(f"gtsam cost beyond the shared grid integration: {slam_only:.3f} ms CPU per step")
    long = None
    if args.long_steps > 0:  # 0 skips part 2
        long = long_drive(args.long_steps)
        print(f"long drive ({args.long_steps} steps, default config, {long['keyframes']} "
              f"keyframes after re-use): {long['cpu_ms_at_100_keyframes']:.3f} ms/step near 100 "
              f"keyframes, {long['cpu_ms_last_2000_steps']:.3f} ms/step over the last 2,000 "
              f"steps (ratio {long['ratio']:.2f}; ATE {long['ate_rmse_m']:.3f} m)")
    city = {}
    for order in args.city_routes.split(",") if args.city_keyframes else []:
        city[order] = c = repeated_city_drive(args.city_keyframes, order, args.city_repeats)
        print(f"large world ({c['world']}, route {order}, {c['keyframes_reached']} keyframes, "
              f"{c['steps']} steps, {c['loop_closures']} closures, {c['repeats']} runs): "
              f"{c['cpu_ms_mean']:.3f} ms/step mean, p99 {c['cpu_ms_p99']:.2f}; "
              f"ratio last/first window {c['ratio']:.2f} (runs: "
              f"{', '.join(f'{r:.2f}' for r in c['ratio_runs'])}); per window "
              f"{ {k: round(v, 3) for k, v in c['cpu_ms_per_step_at_keyframes'].items()} }; "
              f"position error final {c['final_position_error_m']:.2f} m, max "
              f"{c['max_position_error_m']:.2f} m", flush=True)
    stressed = None
    if args.stress_keyframes:
        stressed = stress(args.stress_keyframes)
        key = f"cpu_ms_at_{args.stress_keyframes}"
        print(f"re-use off ({stressed['keyframes_reached']} keyframes, {stressed['steps']} "
              f"steps): {stressed['cpu_ms_at_100']:.3f} ms/step at 100 keyframes, "
              f"{stressed[key]:.3f} at {args.stress_keyframes} (ratio {stressed['ratio']:.2f});"
              f" per window {stressed['cpu_ms_per_step_at_keyframes']}")
    result = {
        "load_average": os.getloadavg()[0],
        "drive": [{k: v for k, v in r.items() if not k.startswith("_")} for r in rows],
        "gtsam_minus_grid_cpu_ms": slam_only,
        "long_drive": long,
        "city_drives": city or None,
        "stress": stressed,
    }
    if args.json is not None:
        write_json(args.json, result)
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()

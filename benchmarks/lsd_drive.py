"""How often LSD fires on a scripted *productive* drive in env2.

A waypoint follower drives the env's three actions (forward, left, right at 0.2 m/s) along
straight segments and turns through the unexplored side room door, the corridor loop and the
upper-left room of env2. LSD only observes (the episode is not ended); after each detection
its detectors are reset, as a new episode would start, and counting continues. For the
paper's defaults (α = 0.98, Ω = 10, T = 20 s, β = 0.05, 24 uniform beams) and a few
alternatives it prints the first detection step, detections per 100 steps and the share of
steps with ``F(t) = 1``, plus the distribution of the consecutive-scan cosine similarity.

    python benchmarks/lsd_drive.py [--backend oracle] [--json benchmarks/results/lsd_drive.json]
"""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np

from pulslam.atomic import write_json
from pulslam.observation import sample_beams
from pulslam.run import ExplorationRun
from pulslam.stagnation import LSD, RateRule, epsilon

WAYPOINTS = [
    (2.6, 1.45), (4.3, 1.45), (5.5, 1.9), (8.3, 1.9), (8.8, 3.3), (8.8, 4.4), (8.0, 5.3),
    (4.3, 5.1), (3.0, 5.05), (2.3, 4.2), (0.8, 4.0), (0.8, 5.7),
]
"""env2 route from the start (1, 2, 0): side room → lower door → corridor loop (south, east,
north, west) → upper door → upper-left room."""

ACTIONS = ((0.2, 0.0), (0.2, 0.4), (0.2, -0.4))


def drive(backend: str, seed: int = 0, max_steps: int = 2000) -> dict[str, np.ndarray]:
    """Follow :data:`WAYPOINTS`; record every step's scan, Δc_t and command."""
    run = ExplorationRun("env2", backend, seed=seed)
    rep = run.reset()
    scans = [rep.scan.ranges.copy()]
    deltas, speeds, collided = [], [], 0
    wp = 0
    while wp < len(WAYPOINTS) and len(deltas) < max_steps:
        x, y, th = rep.true_pose
        gx, gy = WAYPOINTS[wp]
        if math.hypot(gx - x, gy - y) < 0.3:
            wp += 1
            continue
        err = math.atan2(math.sin(math.atan2(gy - y, gx - x) - th),
                         math.cos(math.atan2(gy - y, gx - x) - th))
        a = 1 if err > 0.1 else 2 if err < -0.1 else 0
        v, w = ACTIONS[a]
        rep = run.step(v, w)
        collided += rep.collided
        if rep.collided:
            break
        scans.append(rep.scan.ranges.copy())
        deltas.append(rep.delta_area)
        speeds.append(v)
    return {
        "scans": np.asarray(scans),
        "deltas": np.asarray(deltas),
        "speeds": np.asarray(speeds),
        "collisions": np.asarray(collided),
        "waypoints_reached": np.asarray(wp),
        "coverage": np.asarray(rep.coverage),
        "completeness": np.asarray(run.completeness()),
        "path_m": np.asarray(run.path_length),
        "dt": np.asarray(run.dt),
        "area_env": np.asarray(run.world.area_env),
        "t_max": np.asarray(run.world.t_max),
    }


def stuck(backend: str, seed: int = 0, steps: int = 300) -> dict[str, np.ndarray]:
    """Drive into the side-room wall of env2 and keep commanding forward (a stuck robot)."""
    run = ExplorationRun("env2", backend, seed=seed)
    rep = run.reset(start=np.array([3.0, 2.5, 0.0]))
    while not rep.collided:
        rep = run.step(0.2, 0.0)
    scans = [rep.scan.ranges.copy()]
    deltas = []
    for _ in range(steps):
        rep = run.step(0.2, 0.0)
        scans.append(rep.scan.ranges.copy())
        deltas.append(rep.delta_area)
    return {
        "scans": np.asarray(scans), "deltas": np.asarray(deltas),
        "speeds": np.full(steps, 0.2), "dt": np.asarray(run.dt),
        "area_env": np.asarray(run.world.area_env), "t_max": np.asarray(run.world.t_max),
    }


def replay(rec: dict[str, np.ndarray], alpha: float, omega: int, n_beams: int, window: float,
           beta: float, full: bool = False, rate: RateRule = "window") -> dict[str, Any]:
    """Run LSD over a recorded drive; reset it after each detection."""
    eps = epsilon(float(rec["area_env"]), float(rec["t_max"]), beta)
    lsd = LSD(alpha, omega, window, eps, rate=rate)
    dt = float(rec["dt"])
    n = 360 if full else n_beams

    def vec(r: np.ndarray) -> np.ndarray:
        return sample_beams(r, n, "uniform", 3.5)

    lsd.lidar.update(vec(rec["scans"][0]))
    reasons: list[tuple[int, str]] = []
    flagged = 0
    sims = []
    for k, (d, v) in enumerate(zip(rec["deltas"], rec["speeds"], strict=True)):
        reason = lsd.update(vec(rec["scans"][k + 1]), float(d), dt, float(v))
        sims.append(lsd.lidar.similarity)
        if reason is not None:
            reasons.append((k + 1, reason))
            flagged += 1
            lsd.reset()
            lsd.lidar.update(vec(rec["scans"][k + 1]))
    steps = len(rec["deltas"])
    s = np.asarray([x for x in sims if not math.isnan(x)])
    return {
        "alpha": alpha, "omega": omega, "n_beams": n, "window_s": window, "beta": beta,
        "epsilon": eps, "rate": rate,
        "steps": steps,
        "detections": len(reasons),
        "lidar_static": sum(r == "lidar_static" for _, r in reasons),
        "map_stagnation": sum(r == "map_stagnation" for _, r in reasons),
        "first_detection_step": reasons[0][0] if reasons else -1,
        "detections_per_100_steps": 100.0 * len(reasons) / steps,
        "share_steps_cos_gt_alpha": float(np.mean(s > alpha)),
        "cos_p5": float(np.percentile(s, 5)),
        "cos_median": float(np.median(s)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backend", default="oracle")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", default="benchmarks/results/lsd_drive.json")
    args = parser.parse_args()
    rec = drive(args.backend, args.seed)
    deltas = rec["deltas"]
    print(f"drive: {deltas.size} steps ({deltas.size * float(rec['dt']):.0f} s), "
          f"{float(rec['path_m']):.1f} m, waypoints {int(rec['waypoints_reached'])}/"
          f"{len(WAYPOINTS)}, collisions {int(rec['collisions'])}, "
          f"coverage {float(rec['coverage']):.2f}, completeness {float(rec['completeness']):.2f}, "
          f"steps with Δc > 0: {np.mean(deltas > 0):.0%}")
    settings = [
        (0.98, 10, 24, 20.0, 0.05, False),  # the paper (Table 1)
        (0.99, 10, 24, 20.0, 0.05, False),
        (0.995, 10, 24, 20.0, 0.05, False),
        (0.999, 10, 24, 20.0, 0.05, False),
        (0.9995, 10, 24, 20.0, 0.05, False),
        (0.9997, 10, 24, 20.0, 0.05, False),
        (0.98, 10, 360, 20.0, 0.05, True),
        (0.98, 50, 24, 20.0, 0.05, False),
        (0.9999, 10, 24, 20.0, 0.05, False),
        (0.98, 10, 24, 20.0, 0.05, False, "step"),  # the first (2026-12-14) per-step map rule
        (0.9995, 10, 24, 20.0, 0.05, False, "step"),
        (0.9999, 10, 24, 20.0, 0.05, False, "step"),  # lidar detector blind: map rule alone
    ]
    rows = [replay(rec, *s) for s in settings]
    stuck_rec = stuck(args.backend, args.seed)
    stuck_rows = [replay(stuck_rec, *s) for s in settings]
    print("productive drive (every detection is a false alarm):")
    _table(rows)
    print(f"stuck against a wall, {stuck_rec['deltas'].size} steps commanding forward "
          "(every detection is right):")
    _table(stuck_rows)
    write_json(args.json, {
        "benchmark": "lsd_drive", "backend": args.backend, "steps": int(deltas.size),
        "path_m": float(rec["path_m"]), "collisions": int(rec["collisions"]),
        "share_steps_delta_positive": float(np.mean(deltas > 0)), "results": rows,
        "stuck_results": stuck_rows,
    })


def _table(rows: list[dict[str, Any]]) -> None:
    print(f"{'alpha':>7} {'Ω':>3} {'N':>4} {'T s':>4} {'rate':>6} {'ε m²/s':>8} {'det':>4} "
          f"{'lidar':>5} "
          f"{'map':>4} {'first':>5} {'/100st':>6} {'cos>α':>6} {'cos p5':>7} {'cos med':>7}")
    for r in rows:
        print(f"{r['alpha']:>7} {r['omega']:>3} {r['n_beams']:>4} {r['window_s']:>4.0f} "
              f"{r['rate']:>6} {r['epsilon']:>8.4f} {r['detections']:>4} {r['lidar_static']:>5} "
              f"{r['map_stagnation']:>4} {r['first_detection_step']:>5} "
              f"{r['detections_per_100_steps']:>6.1f} {r['share_steps_cos_gt_alpha']:>6.2f} "
              f"{r['cos_p5']:>7.4f} {r['cos_median']:>7.4f}")


if __name__ == "__main__":
    main()

"""Is the SLAM covariance trustworthy? NEES of the 3-DoF pose on seeded frontier drives.

For every simulator step of a frontier-explorer drive (``--time`` simulated seconds, default
300; collisions do not end it), the normalised estimation error squared

    NEES_t = ξ_tᵀ Σ_t⁻¹ ξ_t,   ξ_t = est_t⁻¹ ⊕ true_t  (the error in the estimate's local
                                                      frame, the backends' covariance frame)

with ``Σ_t`` the backend's reported covariance. A consistent 3-DoF estimator has mean NEES 3
(χ²₃) and 5 % of its steps beyond 7.81 (the 95 % bound). The bar: mean in [1, 6] for the
``gtsam`` and ``odometry`` backends in every world, averaged over the seeds. Worlds: env2,
env3, env4 and the first world of the ``rooms`` and ``house`` test splits (seed 1,000,000);
seeds 0–5 (simulator and explorer). One drive's mean NEES is nearly one sample, not many: its
steps share the same drift, so a consistent estimator gives per-drive means from 0.3 to 10;
six drives per world make the average worth comparing with [1, 6] (two did not: odometry's
env2 averaged 0.78 on seeds 0–1 and 2.98 on 0–9). Prints a table and writes JSON
(``--json``, with the commit); ``--factors`` adds, for the
``gtsam`` backend, the NEES of the graph's factors against the true relative poses and the
pose NEES after loop closures (the diagnosis in ``docs/slam.md``).

Usage::

    python benchmarks/nees.py --json benchmarks/results/nees.json   # docs/slam.md
    python benchmarks/nees.py --worlds env2 --seeds 0 --time 60     # quick look
    python benchmarks/nees.py --logs seattle intel    # factor NEES on real logs (reference:
                                                      # the logs' corrected poses)
"""

from __future__ import annotations

import argparse
import itertools
import time
from pathlib import Path
from typing import Any

import numpy as np
from bench_slam_logs import LOGS, ODOM_NOISE
from provenance import short_commit

from pulslam.atomic import write_json
from pulslam.config import load_config
from pulslam.explore.base import make_explorer
from pulslam.run import ExplorationRun
from pulslam.slam.consistency import factor_nees, nees_stats, pose_nees
from pulslam.types import FloatArray, between

WORLDS = ("env2", "env3", "env4", "generated:rooms/1000000",
          "generated:house/1000000")


def nees_of_drive(world: str, backend: str, seed: int, max_time: float,
                  overrides: tuple[str, ...] = (), *, factors: bool = False,
                  after_closure_steps: int = 50) -> dict[str, Any]:
    """Drive ``world`` with the frontier explorer and return the NEES statistics.

    With ``factors`` (backends with a pose graph) the result also holds the NEES of the
    graph's factors by kind (:func:`~pulslam.slam.consistency.factor_nees`), the pose NEES
    of the ``after_closure_steps`` steps after each accepted loop closure and of the others,
    the mean normalised squared error of each pose axis (local x, y, θ), and the NEES split
    into its heading part ``ξθ² / Σθθ`` (χ²₁) and the position part given the heading (χ²₂).
    """
    config = load_config(None, overrides)
    run = ExplorationRun(world, backend, config, seed=seed)
    run.reset(seed=seed)
    explorer = make_explorer("frontier", config, seed=seed)
    explorer.reset(run)
    values: list[float] = []
    axes: list[FloatArray] = []
    heading: list[float] = []  # the θ part of the NEES; the rest is position given heading
    since_closure: list[int] = []
    last_loops, steps_since = 0, 1 << 30
    t0 = time.perf_counter()
    while run.time < max_time - 1e-9:
        cmd = explorer.command(run)
        if cmd is None:
            break
        report = run.step(float(cmd[0]), float(cmd[1]))
        est = report.estimate
        cov = np.asarray(est.covariance)
        values.append(pose_nees(est.pose, cov, report.true_pose))
        err = between(np.asarray(est.pose), np.asarray(report.true_pose))
        axes.append(err**2 / np.diag(cov))
        heading.append(float(err[2] ** 2 / cov[2, 2]))
        steps_since = 0 if est.loop_closures > last_loops else steps_since + 1
        last_loops = est.loop_closures
        since_closure.append(steps_since)
    v = np.asarray(values)
    stats = nees_stats(v)
    out: dict[str, Any] = {
        "world": world, "backend": backend, "seed": seed, "steps": stats["n"],
        "sim_time_s": float(run.time), "mean_nees": stats["mean"],
        "median_nees": stats["median"], "beyond_95": stats["beyond_95"],
        "ate_rmse_m": float(run.ate_rmse()), "wall_s": time.perf_counter() - t0,
    }
    graph = getattr(run.backend, "pose_graph", None)
    if factors and graph is not None and v.size:
        after = np.asarray(since_closure) < after_closure_steps
        out["factors"] = factor_nees(graph.edges, run.backend.keyframe_rows(),
                                     run.true_path)
        out["after_closure"] = nees_stats(v[after])
        out["elsewhere"] = nees_stats(v[~after])
        out["pose_axis_mean"] = [float(a) for a in np.mean(axes, axis=0)]
        out["pose_heading_mean"] = float(np.mean(heading))
        out["pose_position_given_heading_mean"] = float(np.mean(v - np.asarray(heading)))
        records = run.backend.closure_records()["records"]  # type: ignore[attr-defined]
        out["closures_by_nis"] = closures_by_nis(records, np.asarray(run.true_path))
    return out


NIS_BANDS = (0.0, 3.0, 7.81, 11.34, float("inf"))
"""Bands of a gated closure's χ² against the graph (``nis`` in its record) for ``--factors``."""


def closures_by_nis(records: list[dict[str, Any]], truth: FloatArray) -> list[dict[str, Any]]:
    """Gated closures with a ``nis`` (innovation gate on), by NIS band: count, mean true NEES.

    A closure's true NEES is its ``delta`` against the true relative pose of its two rows,
    with its ``covariance``; ``--set slam.loop_closure.innovation_gate=1e9`` measures the NIS
    without refusing anything.
    """
    rows = []
    for r in records:
        if r["source"] != "gate" or "nis" not in r:
            continue
        err = between(np.asarray(r["delta"]),
                      between(truth[int(r["candidate_row"])], truth[int(r["row"])]))
        rows.append((float(r["nis"]), float(err @ np.linalg.solve(np.asarray(r["covariance"]),
                                                                  err)), r["outcome"]))
    out = []
    for lo, hi in itertools.pairwise(NIS_BANDS):
        band = [(t, o) for n, t, o in rows if lo <= n < hi]
        out.append({"nis_from": lo, "nis_to": hi, "n": len(band),
                    "accepted": sum(o == "accepted" for _, o in band),
                    "true_nees_mean": float(np.mean([t for t, _ in band])) if band else None})
    return out


def factor_nees_of_log(name: str, overrides: tuple[str, ...] = ()) -> dict[str, Any]:
    """Factor NEES of the ``gtsam`` graph on a bundled CARMEN log against its corrected poses.

    The run is ``benchmarks/bench_slam_logs.py``'s (seed 0, its simulated odometry drift).
    The reference is the log's own corrected trajectory, itself a SLAM result: its errors of
    a centimetre or so count as factor error here, so this bounds the over-confidence from
    above.
    """
    import warnings

    from pulslam.slam.carmen import read_carmen
    from pulslam.slam.offline import run_offline

    data = read_carmen(LOGS[name])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # synthesised time stamps
        run = run_offline(data.lasers, backend="gtsam", config=load_config(None, overrides).slam,
                          seed=0, odom_noise=ODOM_NOISE)
    graph = run.backend.pose_graph  # type: ignore[attr-defined]
    reference = data.reference_poses()
    records = run.backend.closure_records()["records"]  # type: ignore[attr-defined]
    return {"log": name,
            "factors": factor_nees(graph.edges,
                                   run.backend.keyframe_rows(),  # type: ignore[attr-defined]
                                   reference),
            "closures_by_nis": closures_by_nis(records, reference)}


def _print_factors(r: dict[str, Any]) -> None:
    """The ``--factors`` part of one drive, indented under its row."""
    for kind, f in sorted(r["factors"].items()):  # factor NEES by kind
        axis = " ".join(f"{a:.2f}" for a in f["axis_mean"])
        print(f"    {kind:<9} factors {f['n']:>5}  mean {f['mean']:7.2f}  median "
              f"{f['median']:6.2f}  >7.81 {100 * f['beyond_95']:5.1f}%  axes x y θ {axis}")
    for b in r["closures_by_nis"]:
        if b["n"]:
            print(f"    gated closures NIS {b['nis_from']:g}–{b['nis_to']:g}: {b['n']:>4} "
                  f"({b['accepted']} accepted), true NEES {b['true_nees_mean']:.2f}")
    if "after_closure" not in r:  # a log: no pose NEES
        return
    for part in ("after_closure", "elsewhere"):
        f = r[part]
        print(f"    pose {part:<13} steps {f['n']:>5}  mean {f['mean']:7.2f}  "
              f">7.81 {100 * f['beyond_95']:5.1f}%")
    print("    pose axes x y θ " + " ".join(f"{a:.2f}" for a in r["pose_axis_mean"])
          + f"  NEES = θ {r['pose_heading_mean']:.2f} + position | θ "
          f"{r['pose_position_given_heading_mean']:.2f}")


def main(argv: list[str] | None = None) -> None:
    """Command-line entry (see the module doc)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worlds", nargs="+", default=list(WORLDS))
    parser.add_argument("--backends", nargs="+", default=["gtsam", "odometry"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4, 5])
    parser.add_argument("--time", type=float, default=300.0, help="simulated s per drive")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--factors", action="store_true",
                        help="also the NEES of the pose graph's factors by kind, and the pose "
                        "NEES after closures (gtsam)")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        help="config override key=value (repeatable)")
    parser.add_argument("--logs", nargs="+", default=None,
                        help="instead: the factor NEES of the gtsam graph on these bundled "
                        "CARMEN logs against their corrected poses (and the gated closures "
                        "by NIS band with the innovation gate on)")
    args = parser.parse_args(argv)
    if args.logs is not None:
        logs = [factor_nees_of_log(name, tuple(args.overrides)) for name in args.logs]
        for r in logs:
            print(r["log"])
            _print_factors(r)
        if args.json is not None:
            write_json(args.json, {"overrides": args.overrides, "logs": logs})
        return
    rows = []
    print(f"{'world':<20} {'backend':<9} {'seed':>4} {'steps':>6} {'mean':>7} {'median':>7} "
          f"{'>7.81':>6} {'ATE m':>7}")
    for world in args.worlds:
        for backend in args.backends:
            for seed in args.seeds:
                r = nees_of_drive(world, backend, seed, args.time, tuple(args.overrides),
                                  factors=args.factors)
                rows.append(r)
                print(f"{world:<20} {backend:<9} {seed:>4} {r['steps']:>6} "
                      f"{r['mean_nees']:>7.2f} {r['median_nees']:>7.2f} "
                      f"{100 * r['beyond_95']:>5.1f}% {r['ate_rmse_m']:>7.3f}", flush=True)
                if "factors" in r:
                    _print_factors(r)
    summary: dict[str, Any] = {}
    for world in args.worlds:
        for backend in args.backends:
            means = [r["mean_nees"] for r in rows if r["world"] == world
                     and r["backend"] == backend]
            summary[f"{world}|{backend}"] = {"mean_nees": float(np.mean(means)),
                                             "min_drive": float(np.min(means)),
                                             "max_drive": float(np.max(means)),
                                             "in_bar": bool(1.0 <= np.mean(means) <= 6.0)}
            print(f"{world:<20} {backend:<9}  mean over {len(means)} seeds "
                  f"{np.mean(means):7.2f} (drives {np.min(means):.2f}–{np.max(means):.2f}) "
                  f"{'in' if 1.0 <= np.mean(means) <= 6.0 else 'outside'} [1, 6]")
    if args.json is not None:
        write_json(args.json, {"commit": short_commit(), "time_s": args.time, "seeds": args.seeds,
                               "overrides": args.overrides, "runs": rows,
                               "per_world_backend": summary})


if __name__ == "__main__":
    main()

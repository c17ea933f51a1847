"""Offline SLAM on every bundled CARMEN log: one table, one JSON, one map figure per log.

For each log in ``pulslam/data`` (Intel and the five Radish logs in ``pulslam/data/carmen``)
the default ``gtsam`` backend runs with the default simulated odometry drift (seed 0, as
``pulslam slam --log FILE --seed 0``; ``--seeds 0 1 2 3 4`` runs every log with each drift
seed and adds, per log, how many seeds meet the bar: one drift realisation can close a loop
that another misses). Reported per log: scans, path length, ATE after
rigid alignment (poses paired with the reference by scan order), the bar
``max(0.25 m, 0.1 % of the path)``, odometry-only ATE and the ratio, mean consecutive
keyframe error, loop closures accepted / rejected (and by kind), the accepted closures' errors
against the reference (per kind), wall and CPU time.

Usage::

    python benchmarks/bench_slam_logs.py --json benchmarks/results/bench_slam_logs.json \\
        --figures docs/figures/slam_logs
    python benchmarks/bench_slam_logs.py --logs intel seattle     # a subset
    python benchmarks/bench_slam_logs.py --log-file aces-corrected.log.gz   # your own
        # corrected CARMEN logs (repeatable; their logged poses are the reference), alone or
        # with --logs
    python benchmarks/bench_slam_logs.py --seeds 0 1 2 3 4 --json benchmarks/results/\
        bench_slam_logs_seeds.json                                 # five drift seeds
    python benchmarks/bench_slam_logs.py --set slam.matcher.refine_iterations=3  # one setting,
                                                                   # every log (one table)
    python benchmarks/bench_slam_logs.py --seeds 0 1 2 --every 2   # stress: every 2nd scan;
        # also --max-range 8 (an 8 m laser), --crop-fov 120 (degrees), --noise-scale 2 (drift)
    python benchmarks/bench_slam_logs.py --scan-consistency        # + how well consecutive
        # keyframe scans line up at the estimate and at the reference (pulslam.slam.
        # scan_consistency): the reference is a particle filter's output, not ground truth
"""

from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from provenance import short_commit

from pulslam.atomic import write_json
from pulslam.config import PulslamConfig
from pulslam.errors import InvalidArgumentError
from pulslam.interop.carmen_log import run_carmen_log
from pulslam.interop.tum import read_tum
from pulslam.slam.carmen import read_carmen
from pulslam.slam.log_variants import LogVariant

DATA = Path(__file__).resolve().parents[1] / "pulslam" / "data"
ODOM_NOISE = (0.05, 0.01, 0.05, 0.5)
"""Simulated odometry drift of every log: ``(trans_frac, trans_abs_m, rot_frac, rot_abs_deg)``."""
LOGS = {
    "intel": DATA / "intel-corrected.log.gz",
    "freiburg-079": DATA / "carmen" / "freiburg-079-corrected.log.gz",
    "freiburg-101": DATA / "carmen" / "freiburg-101-corrected.log.gz",
    "seattle": DATA / "carmen" / "seattle-corrected.log.gz",
    "csail": DATA / "carmen" / "csail-corrected.log.gz",
    "infinite-corridor": DATA / "carmen" / "infinite-corridor-corrected.log.gz",
}


def _read_map(stem: Path) -> tuple[np.ndarray, float, np.ndarray]:
    """``(state, resolution, origin)`` of a trinary ROS map written by ``save_ros_map``."""
    import yaml

    meta = yaml.safe_load((stem.with_suffix(".yaml")).read_text())
    data = stem.with_suffix(".pgm").read_bytes()
    header: list[bytes] = []
    pos = 0
    while len(header) < 4:  # P5, width, height, maxval; '#' lines are comments
        end = data.index(b"\n", pos)
        line = data[pos:end]
        pos = end + 1
        if not line.startswith(b"#"):
            header.extend(line.split())
    w, h = int(header[1]), int(header[2])
    pixels = np.frombuffer(data[pos : pos + w * h], dtype=np.uint8).reshape(h, w)[::-1]
    state = np.full((h, w), -1, dtype=np.int8)
    state[pixels == 0] = 100
    state[pixels == 254] = 0
    return state, float(meta["resolution"]), np.asarray(meta["origin"][:2], dtype=np.float64)


def closure_errors(records: list[dict[str, Any]], reference: np.ndarray) -> dict[str, Any]:
    """Per source: accepted closures, median and max error (m), count beyond 1 m.

    The error of a closure is the distance between its measured ``delta`` and the relative
    pose of the log's reference poses at its two trajectory rows.
    """
    from pulslam.types import between

    errors: dict[str, list[float]] = {}
    for r in records:
        if r.get("outcome") != "accepted" or "delta" not in r:
            continue
        true = between(reference[r["candidate_row"]], reference[r["row"]])
        err = float(np.hypot(r["delta"][0] - true[0], r["delta"][1] - true[1]))
        errors.setdefault(str(r["source"]), []).append(err)
    return {k: {"accepted": len(v), "median_m": float(np.median(v)), "max_m": float(np.max(v)),
                "beyond_1m": int(np.sum(np.array(v) > 1.0))} for k, v in sorted(errors.items())}


def bench_log(name: str, seed: int, figures: Path | None,
              config: PulslamConfig | None = None, *, variant: LogVariant | None = None,
              noise_scale: float = 1.0, scan_consistency: bool = False,
              path: Path | None = None) -> dict[str, Any]:
    """Run one log with ``config`` (default: the built-in one); returns its row (and draws its
    map figure if ``figures`` is set). ``variant`` thins the log, ``noise_scale`` multiplies
    the drift, ``scan_consistency`` adds the scan-consistency check of both pose sets.
    ``path``: the log file (default: the bundled log ``name``)."""
    import warnings

    from pulslam.slam.stamps import StampWarning

    log = LOGS[name] if path is None else path
    reference = np.array([las.pose for las in _lasers(log, variant)])
    with tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore", StampWarning)
        out = Path(tmp)
        s = run_carmen_log(log, out, backend="gtsam",
                           config=config if config is not None else PulslamConfig(), seed=seed,
                           odom_noise=_scaled(ODOM_NOISE, noise_scale),
                           variant=variant, scan_consistency=scan_consistency)
        if figures is not None:
            from pulslam.plots.maps import plot_slam_map

            figures.mkdir(parents=True, exist_ok=True)
            state, resolution, origin = _read_map(out / "map")
            _, est = read_tum(out / "trajectory.tum")
            plot_slam_map(figures / f"{name}.png", state, resolution, origin,
                          true_path=reference, estimated_path=est,
                          title=f"{name}: ATE {s['ate_rmse_m']:.3f} m (reference solid, "
                                f"estimate dashed)",
                          dpi=110)
    path = s["path_length_m"]
    bar = max(0.25, 1e-3 * path)
    closures = s.get("closures", {})
    row: dict[str, Any] = {
        "log": name, "seed": seed, "scans": s["scans"], "path_m": path, "ate_m": s["ate_rmse_m"],
        "ate_bar_m": bar, "odometry_ate_m": s["odometry_ate_rmse_m"],
        "ate_ratio": s["ate_rmse_m"] / s["odometry_ate_rmse_m"],
        "consecutive_error_m": s["rel_trans_error_m"],
        "loop_closures": s["loop_closures"], "rejected_loop_closures": s["rejected_loop_closures"],
        "closures_by_kind": closures.get("by_kind", {}),
        "closure_errors": closure_errors(closures.get("records", []), reference),
        "stamps_synthesised": s["stamps_synthesised"],
        "run_time_s": s["run_time_s"], "cpu_time_s": s["cpu_time_s"],
        "meets_bar": bool(s["ate_rmse_m"] <= bar and s["ate_rmse_m"] <= 0.1 * s[
            "odometry_ate_rmse_m"] and s["rel_trans_error_m"] <= 0.03),
    }
    if "scan_consistency" in s:
        row["scan_consistency"] = s["scan_consistency"]
    return row


def _scaled(noise: tuple[float, float, float, float],
            scale: float) -> tuple[float, float, float, float]:
    """``noise`` with every term multiplied by ``scale``."""
    return (scale * noise[0], scale * noise[1], scale * noise[2], scale * noise[3])


def _lasers(log: Path, variant: LogVariant | None) -> list[Any]:
    """The scans of the log file ``log`` as the run saw them (thinned by ``variant``)."""
    lasers = read_carmen(log).lasers
    return lasers if variant is None else variant.apply(lasers)


def main(argv: list[str] | None = None) -> None:
    """Command-line entry (see the module doc)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--logs", nargs="+", default=None, choices=list(LOGS),
                        help="bundled logs (default: all, or none with --log-file)")
    parser.add_argument("--log-file", dest="log_files", type=Path, action="append",
                        default=[], metavar="PATH", help="a corrected CARMEN log of your own "
                        "(.log or .gz; repeatable): its logged poses are the reference")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--seeds", type=int, nargs="+", default=None,
                        help="several drift seeds (overrides --seed; figures of the first)")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--figures", type=Path, default=None, help="folder of map PNGs")
    parser.add_argument("--config", type=Path, default=None, help="YAML config file")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE", help="config override, e.g. "
                        "slam.loop_closure.place_recognition=false (repeatable)")
    parser.add_argument("--every", type=int, default=1, help="stress: every k-th scan only")
    parser.add_argument("--max-range", type=float, default=None,
                        help="stress: returns beyond this many metres become no-returns")
    parser.add_argument("--crop-fov", type=float, default=None,
                        help="stress: keep the beams within ±crop_fov/2 degrees")
    parser.add_argument("--noise-scale", type=float, default=1.0,
                        help="stress: multiply the simulated odometry drift")
    parser.add_argument("--scan-consistency", action="store_true",
                        help="also check how well consecutive keyframe scans line up at the "
                        "estimate and at the reference")
    args = parser.parse_args(argv)
    from pulslam.config import load_config
    from pulslam.errors import PulslamError

    try:
        config = load_config(args.config, args.overrides)
        if not (math.isfinite(args.noise_scale) and args.noise_scale >= 0):
            raise InvalidArgumentError(f"--noise-scale {args.noise_scale}: expected ≥ 0")
        variant = LogVariant(every=args.every, max_range=args.max_range,
                             fov=None if args.crop_fov is None else math.radians(args.crop_fov))
        runs = log_runs(args.logs, args.log_files)
    except PulslamError as err:
        parser.exit(2, f"bench_slam_logs: error: {err}\n")
    print(f"{'log':<18} {'scans':>6} {'path m':>7} {'ATE m':>7} {'bar m':>6} {'odo ATE':>8} "
          f"{'ratio':>6} {'consec cm':>9} {'closures':>9} {'rej':>5} {'wall s':>7} "
          f"{'cpu s':>7} bar")
    rows = []
    seeds = args.seeds if args.seeds else [args.seed]
    for (name, path), seed in ((run, s) for run in runs.items() for s in seeds):
        r = bench_log(name, seed, args.figures if seed == seeds[0] else None, config,
                      variant=variant, noise_scale=args.noise_scale,
                      scan_consistency=args.scan_consistency, path=path)
        rows.append(r)
        label = name if len(seeds) == 1 else f"{name}/{seed}"
        print(f"{label:<18} {r['scans']:>6} {r['path_m']:>7.0f} {r['ate_m']:>7.3f} "
              f"{r['ate_bar_m']:>6.3f} {r['odometry_ate_m']:>8.2f} {r['ate_ratio']:>6.3f} "
              f"{100 * r['consecutive_error_m']:>9.2f} {r['loop_closures']:>9} "
              f"{r['rejected_loop_closures']:>5} {r['run_time_s']:>7.1f} {r['cpu_time_s']:>7.1f} "
              f"{'yes' if r['meets_bar'] else 'no'}", flush=True)
        if "scan_consistency" in r:
            est, ref = r["scan_consistency"]["estimate"], r["scan_consistency"]["reference"]
            print(f"{'':<18} pair correction estimate {100 * est['correction_mean_m']:.2f} cm "
                  f"(χ² {est['correction_chi2_median']:.1f}), reference "
                  f"{100 * ref['correction_mean_m']:.2f} cm (χ² "
                  f"{ref['correction_chi2_median']:.1f})", flush=True)
    summary = seed_summary(rows)
    if len(seeds) > 1:
        for name, v in summary.items():
            print(f"{name:<18} bar met with {v['meets_bar']}/{v['seeds']} drift seeds; ATE "
                  f"median {v['ate_median_m']:.3f} m, max {v['ate_max_m']:.3f} m; consecutive "
                  f"error max {100 * v['consecutive_max_m']:.2f} cm")
    if args.json is not None:
        write_json(args.json, {"commit": short_commit(), "seed": args.seed, "seeds": seeds,
                               "backend": "gtsam",
                               "config": None if args.config is None else str(args.config),
                               "overrides": list(args.overrides),
                               "odom_noise": list(_scaled(ODOM_NOISE, args.noise_scale)),
                               "variant": variant.describe(), "logs": rows,
                               "per_log": summary})


def log_runs(logs: list[str] | None, files: list[Path]) -> dict[str, Path]:
    """Name → file of every log to run: the bundled ``logs`` (all when ``None`` and no
    ``files``), then ``files`` named by their stem without ``.gz`` / ``.log`` / ``-corrected``.

    Raises:
        InvalidArgumentError: a file that does not exist, or two logs of one name.
    """
    runs = {n: LOGS[n] for n in (logs if logs is not None else [] if files else list(LOGS))}
    for f in files:
        if not f.is_file():
            raise InvalidArgumentError(f"--log-file {f}: no such file (expected a CARMEN log, "
                                       ".log or .gz)")
        name = f.name.removesuffix(".gz").removesuffix(".log").removesuffix("-corrected")
        if name in runs:
            raise InvalidArgumentError(f"--log-file {f}: a log named {name!r} is already in "
                                       "the run; rename the file")
        runs[name] = f
    return runs


def seed_summary(rows: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per log over its rows (drift seeds): seeds, how many meet the bar, ATE median / max."""
    out: dict[str, dict[str, Any]] = {}
    for name in dict.fromkeys(r["log"] for r in rows):
        mine = [r for r in rows if r["log"] == name]
        ate = [r["ate_m"] for r in mine]
        out[name] = {"seeds": len(mine), "meets_bar": sum(r["meets_bar"] for r in mine),
                     "ate_median_m": float(np.median(ate)), "ate_max_m": float(np.max(ate)),
                     "consecutive_max_m": float(max(r["consecutive_error_m"] for r in mine))}
    return out


if __name__ == "__main__":
    main()

"""Offline SLAM on a CARMEN log whose poses are already corrected (e.g. the Intel lab log).

The log's laser poses are the **reference** trajectory. Raw odometry is simulated from it:
for the increment ``u_k = ref_{k−1}⁻¹ ⊕ ref_k`` between consecutive scans (robot frame of
the earlier scan) the backend receives ``ũ_k = u_k + ε_k`` with independent Gaussian
``ε_k ~ N(0, diag(σ_t², σ_t², σ_r²))``, ``σ_t = trans_frac·‖u_k,xy‖ + trans_abs`` [m],
``σ_r = rot_frac·|u_k,θ| + rot_abs`` [rad], drawn from ``numpy.random.default_rng(seed)``
in scan order (x, y, θ per increment), and the same diagonal as the odometry covariance.

Outputs in the result folder (each written atomically):

* ``trajectory.tum`` — the backend's trajectory, one pose per scan, stamped with the
  scan's log time (TUM: ``t x y z qx qy qz qw``);
* ``map.pgm`` + ``map.yaml`` — the occupancy grid as a ROS map (beams clear free space up to
  ``slam.grid.max_range``, or :data:`MAP_MAX_RANGE` when that is unset);
* ``graph.g2o`` — the pose graph (keyframes and constraints; for backends without a graph,
  the odometry chain of all scans);
* ``summary.json`` — ATE RMSE against the reference (``ate_rmse_m``: after the least-squares
  rigid alignment of Sturm et al. 2012, the TUM benchmark's definition;
  ``ate_rmse_anchored_m``: without alignment, both trajectories starting at the reference's
  first pose), mean translation/rotation error of the relative pose of
  consecutive keyframe pairs, for the SLAM estimate and for the noisy odometry alone (over
  the same pairs), closures, degraded updates and run time.
"""

from __future__ import annotations

import itertools
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from pulslam.atomic import write_json
from pulslam.config import PulslamConfig
from pulslam.errors import DataFormatError, InvalidArgumentError
from pulslam.slam.base import make_backend
from pulslam.slam.carmen import read_carmen
from pulslam.types import FloatArray, Odometry, between, compose, wrap_angle

MAP_MAX_RANGE = 20.0
"""Map range used when ``slam.grid.max_range`` is unset, m: beams (and no-returns) clear free
space only up to here; laser logs report no-returns at the sensor maximum (81.83 m)."""


def drift_increments(
    reference: FloatArray,
    rng: np.random.Generator,
    odom_noise: tuple[float, float, float, float] = (0.05, 0.01, 0.05, 0.5),
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Noisy odometry increments between consecutive reference poses (module doc's model).

    Args:
        reference: ``(K, 3)`` reference poses (world frame).
        rng: the noise source.
        odom_noise: ``(trans_frac, trans_abs_m, rot_frac, rot_abs_deg)``.

    Returns:
        ``(true, noisy, sigmas)``: ``(K−1, 3)`` true increments, ``(K−1, 3)`` noisy ones and
        ``(K−1, 3)`` their standard deviations ``(σ_t, σ_t, σ_r)``.
    """
    tf, ta, rf, ra_deg = (float(v) for v in odom_noise)
    if min(tf, ta, rf, ra_deg) < 0 or not all(map(math.isfinite, (tf, ta, rf, ra_deg))):
        raise InvalidArgumentError(f"odometry noise must be 4 finite numbers ≥ 0, got "
                                   f"{odom_noise!r}")
    n = max(len(reference) - 1, 0)
    true = np.array([between(reference[k], reference[k + 1]) for k in range(n)]).reshape(-1, 3)
    sig_t = tf * np.hypot(true[:, 0], true[:, 1]) + ta
    sig_r = rf * np.abs(true[:, 2]) + math.radians(ra_deg)
    sigmas = np.column_stack((sig_t, sig_t, sig_r))
    noisy = true + rng.standard_normal((n, 3)) * sigmas
    noisy[:, 2] = wrap_angle(noisy[:, 2])
    return true, noisy, sigmas


def integrate_increments(start: FloatArray, increments: FloatArray) -> FloatArray:
    """``(K, 3)`` poses from ``start`` composed with each increment ``(K−1, 3)``."""
    poses = [np.asarray(start, dtype=np.float64)]
    for inc in increments:
        poses.append(compose(poses[-1], inc))
    return np.array(poses)


def ate_rmse(estimate: FloatArray, reference: FloatArray, *, align: bool = False) -> float:
    """RMS position error ``(K, 3)`` vs ``(K, 3)``, optionally after a best-fit SE(2) alignment."""
    est = estimate[:, :2]
    ref = reference[:, :2]
    if align:
        mu_e, mu_r = est.mean(axis=0), ref.mean(axis=0)
        h = (est - mu_e).T @ (ref - mu_r)
        u, _, vt = np.linalg.svd(h)
        rot = vt.T @ u.T
        if np.linalg.det(rot) < 0:
            vt[-1] *= -1
            rot = vt.T @ u.T
        est = (rot @ (est - mu_e).T).T + mu_r
    return float(np.sqrt(np.mean(np.sum((est - ref) ** 2, axis=1))))


def relative_errors(
    estimate: FloatArray, reference: FloatArray, rows: FloatArray
) -> tuple[float, float]:
    """Mean translation [m] and rotation [rad] error of consecutive pairs of ``rows``.

    For each pair ``(a, b)`` of consecutive indices in ``rows``: the error of the estimated
    relative pose ``est_a⁻¹ ⊕ est_b`` against ``ref_a⁻¹ ⊕ ref_b``.
    """
    idx = np.asarray(rows, dtype=np.int64)
    if len(idx) < 2:
        return float("nan"), float("nan")
    et, er = [], []
    for a, b in itertools.pairwise(idx):
        err = between(between(reference[a], reference[b]), between(estimate[a], estimate[b]))
        et.append(math.hypot(err[0], err[1]))
        er.append(abs(err[2]))
    return float(np.mean(et)), float(np.mean(er))


def run_carmen_log(
    log: Path,
    out: Path,
    *,
    backend: str,
    config: PulslamConfig,
    seed: int,
    odom_noise: tuple[float, float, float, float],
    max_scans: int | None = None,
) -> dict[str, Any]:
    """Run ``backend`` on the CARMEN ``log`` with simulated odometry drift; write ``out``.

    Args:
        log: a CARMEN log (``.log`` or gzip) with ``FLASER`` lines carrying corrected poses.
        out: result folder (created).
        backend: registered SLAM backend name.
        config: the run's configuration (its ``slam`` section builds the backend).
        seed: seed of the odometry drift.
        odom_noise: ``(trans_frac, trans_abs_m, rot_frac, rot_abs_deg)`` per increment.
        max_scans: use only the first this many scans (``None`` = all).

    Returns:
        The summary written to ``summary.json``.
    """
    from pulslam.interop.g2o import write_g2o_arrays
    from pulslam.interop.tum import write_tum

    data = read_carmen(log)
    lasers = data.lasers if max_scans is None else data.lasers[:max_scans]
    if len(lasers) < 2:
        raise DataFormatError(f"{log}: need at least 2 FLASER scans, found {len(lasers)}")
    reference = np.array([las.pose for las in lasers])
    stamps = np.array([las.time for las in lasers])
    rng = np.random.default_rng(seed)
    _, noisy, sigmas = drift_increments(reference, rng, odom_noise)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)

    slam_cfg = config.slam
    if slam_cfg.grid.max_range is None:
        # SICK no-returns would otherwise clear free space out to 81.83 m.
        slam_cfg = slam_cfg.model_copy(
            update={"grid": slam_cfg.grid.model_copy(update={"max_range": MAP_MAX_RANGE})})
    slam = make_backend(backend, slam_cfg)
    t0 = time.perf_counter()
    try:
        slam.reset(reference[0], scan=lasers[0].scan)  # type: ignore[call-arg]
    except TypeError:
        slam.reset(reference[0])
    degraded = 0
    statuses: dict[str, int] = {}
    last = None
    for k in range(1, len(lasers)):
        odo = Odometry(delta=noisy[k - 1], covariance=np.diag(sigmas[k - 1] ** 2),
                       time=stamps[k])
        last = slam.update(lasers[k].scan, odo, true_pose=reference[k])
        degraded += int(last.degraded)
        statuses[last.status] = statuses.get(last.status, 0) + 1
    run_time = time.perf_counter() - t0

    trajectory = slam.trajectory()
    odometry_only = integrate_increments(reference[0], noisy)
    kf_rows_fn = getattr(slam, "keyframe_rows", None)
    kf_rows = kf_rows_fn() if kf_rows_fn is not None else np.arange(len(trajectory))
    slam_t, slam_r = relative_errors(trajectory, reference, kf_rows)
    odo_t, odo_r = relative_errors(odometry_only, reference, kf_rows)

    write_tum(out / "trajectory.tum", stamps, trajectory)
    slam.grid.save_ros_map(out / "map")
    graph = getattr(slam, "pose_graph", None)
    if graph is not None and graph.edges:
        edges = graph.edges
        write_g2o_arrays(out / "graph.g2o", slam.keyframe_poses(),  # type: ignore[attr-defined]
                         [(e.i, e.j) for e in edges], np.array([e.delta for e in edges]),
                         np.array([e.information for e in edges]))
    else:
        info = np.array([np.diag(1.0 / s**2) for s in sigmas])
        write_g2o_arrays(out / "graph.g2o", trajectory,
                         [(k, k + 1) for k in range(len(noisy))], noisy, info)

    summary: dict[str, Any] = {
        "log": str(log),
        "backend": backend,
        "seed": seed,
        "odom_noise": list(odom_noise),
        "scans": len(lasers),
        "keyframes": len(kf_rows),
        "ate_rmse_m": ate_rmse(trajectory, reference, align=True),
        "ate_rmse_anchored_m": ate_rmse(trajectory, reference),
        "rel_trans_error_m": slam_t,
        "rel_rot_error_deg": math.degrees(slam_r),
        "odometry_ate_rmse_m": ate_rmse(odometry_only, reference, align=True),
        "odometry_ate_rmse_anchored_m": ate_rmse(odometry_only, reference),
        "odometry_rel_trans_error_m": odo_t,
        "odometry_rel_rot_error_deg": math.degrees(odo_r),
        "loop_closures": int(last.loop_closures) if last is not None else 0,
        "rejected_loop_closures": int(last.rejected_loop_closures) if last is not None else 0,
        "degraded_updates": degraded,
        "statuses": statuses,
        "known_area_m2": float(slam.grid.known_area),
        "map_max_range_m": slam_cfg.grid.max_range,
        "run_time_s": run_time,
        "ms_per_scan": 1e3 * run_time / max(len(lasers) - 1, 1),
    }
    write_json(out / "summary.json", summary)
    return summary

"""Offline SLAM on a CARMEN log whose poses are already corrected (e.g. the Intel lab log).

The log's laser poses are the **reference** trajectory. Raw odometry is simulated from it:
for the increment ``u_k = ref_{k−1}⁻¹ ⊕ ref_k`` between consecutive scans (robot frame of
the earlier scan) the backend receives ``ũ_k = u_k + ε_k`` with independent Gaussian
``ε_k ~ N(0, diag(σ_t², σ_t², σ_r²))``, ``σ_t = trans_frac·‖u_k,xy‖ + trans_abs`` [m],
``σ_r = rot_frac·|u_k,θ| + rot_abs`` [rad], drawn from ``numpy.random.default_rng(seed)``
in scan order (x, y, θ per increment), and the same diagonal as the odometry covariance.

:func:`run_offline` drives a backend over the scans and returns the estimate, the noisy
odometry and the metrics (:mod:`pulslam.slam.metrics`; poses are paired with the reference
by scan order, never by time stamp). Writing the result folder (TUM trajectory, map, g2o
graph, ``summary.json``) is :func:`pulslam.interop.carmen_log.run_carmen_log`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pulslam.errors import InvalidArgumentError
from pulslam.slam.base import SlamBackend, make_backend
from pulslam.slam.carmen import CarmenLaser
from pulslam.slam.config import SlamConfig
from pulslam.slam.metrics import ate_rmse, relative_errors
from pulslam.slam.stamps import StampCheck, check_stamps
from pulslam.types import FloatArray, Odometry, between, compose, wrap_angle

__all__ = ["MAP_MAX_RANGE", "OFFLINE_REINTEGRATE", "OfflineRun", "ate_rmse", "drift_increments",
           "integrate_increments", "relative_errors", "run_offline"]

MAP_MAX_RANGE = 20.0
"""Map range used when ``slam.grid.max_range`` is unset, m: beams (and no-returns) clear free
space only up to here; laser logs report no-returns at the sensor maximum (81.83 m)."""


OFFLINE_REINTEGRATE = 1e9
"""``pose_graph.reintegrate_threshold`` of offline runs, m: the map is rebuilt once at the end
(``rebuild_map``) instead of after every closure."""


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


@dataclass
class OfflineRun:
    """One backend run over a log's scans (arrays in scan order, world frame).

    Attributes:
        backend: the backend after the last scan (its grid, graph, trajectory).
        reference: ``(K, 3)`` the log's poses.
        trajectory: ``(K, 3)`` the backend's estimate of every scan's pose.
        odometry_only: ``(K, 3)`` the noisy odometry integrated from the first pose.
        increments: ``(K−1, 3)`` noisy odometry increments; ``sigmas`` their std devs.
        keyframe_rows: scan index of each keyframe (all scans for keyframe-less backends).
        stamps: the log's stamps and the strictly increasing ones written
            (:mod:`pulslam.slam.stamps`).
        stats: metrics and counters (the offline ``summary.json`` fields).
    """

    backend: SlamBackend
    reference: FloatArray
    trajectory: FloatArray
    odometry_only: FloatArray
    increments: FloatArray
    sigmas: FloatArray
    keyframe_rows: FloatArray
    stamps: StampCheck
    stats: dict[str, Any] = field(default_factory=dict)


def run_offline(
    lasers: list[CarmenLaser],
    *,
    backend: str,
    config: SlamConfig,
    seed: int,
    odom_noise: tuple[float, float, float, float],
) -> OfflineRun:
    """Run ``backend`` over ``lasers`` (scan order) with simulated odometry drift.

    Args:
        lasers: the log's scans with their reference poses (at least 2).
        backend: registered SLAM backend name.
        config: SLAM settings; an unset ``grid.max_range`` becomes :data:`MAP_MAX_RANGE`.
        seed: seed of the odometry drift.
        odom_noise: ``(trans_frac, trans_abs_m, rot_frac, rot_abs_deg)`` per increment.
    """
    if len(lasers) < 2:
        raise InvalidArgumentError(f"need at least 2 scans, got {len(lasers)}")
    reference = np.array([las.pose for las in lasers])
    stamps = check_stamps(np.array([las.time for las in lasers]))
    rng = np.random.default_rng(seed)
    _, noisy, sigmas = drift_increments(reference, rng, odom_noise)
    slam_cfg = config
    if slam_cfg.grid.max_range is None:
        # SICK no-returns would otherwise clear free space out to 81.83 m.
        slam_cfg = slam_cfg.model_copy(
            update={"grid": slam_cfg.grid.model_copy(update={"max_range": MAP_MAX_RANGE})})
    # The map is only written at the end: re-integrating it after every closure (most of the
    # run time on long logs) is skipped and done once, below, where the backend can.
    if slam_cfg.pose_graph.reintegrate_threshold < OFFLINE_REINTEGRATE:
        slam_cfg = slam_cfg.model_copy(update={"pose_graph": slam_cfg.pose_graph.model_copy(
            update={"reintegrate_threshold": OFFLINE_REINTEGRATE})})
    slam = make_backend(backend, slam_cfg)
    rebuild = getattr(slam, "rebuild_map", None)
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        slam.reset(reference[0], scan=lasers[0].scan)  # type: ignore[call-arg]
    except TypeError:
        slam.reset(reference[0])
    degraded = 0
    statuses: dict[str, int] = {}
    last = None
    for k in range(1, len(lasers)):
        odo = Odometry(delta=noisy[k - 1], covariance=np.diag(sigmas[k - 1] ** 2),
                       time=float(stamps.stamps[k]))
        last = slam.update(lasers[k].scan, odo, true_pose=reference[k])  # type: ignore[call-arg]
        degraded += int(last.degraded)
        statuses[last.status] = statuses.get(last.status, 0) + 1
    if rebuild is not None:
        rebuild()
    run_time = time.perf_counter() - t0
    cpu_time = time.process_time() - c0

    trajectory = slam.trajectory()
    odometry_only = integrate_increments(reference[0], noisy)
    kf_rows_fn = getattr(slam, "keyframe_rows", None)
    kf_rows = kf_rows_fn() if kf_rows_fn is not None else np.arange(len(trajectory))
    slam_t, slam_r = relative_errors(trajectory, reference, kf_rows)
    odo_t, odo_r = relative_errors(odometry_only, reference, kf_rows)
    path = float(np.sum(np.hypot(*np.diff(reference[:, :2], axis=0).T)))
    closures_fn = getattr(slam, "closure_records", None)
    stats: dict[str, Any] = {
        "scans": len(lasers),
        "path_length_m": path,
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
        "stamps_synthesised": stamps.synthesised,
        "stamps_non_increasing": stamps.non_increasing,
        "stamps_period_s": stamps.period if stamps.synthesised else None,
        "statuses": statuses,
        "known_area_m2": float(slam.grid.known_area),
        "map_max_range_m": slam_cfg.grid.max_range,
        "run_time_s": run_time,
        "cpu_time_s": cpu_time,
        "ms_per_scan": 1e3 * run_time / max(len(lasers) - 1, 1),
    }
    if closures_fn is not None:
        stats["closures"] = closures_fn()
    return OfflineRun(slam, reference, trajectory, odometry_only, noisy, sigmas, kf_rows, stamps,
                      stats)

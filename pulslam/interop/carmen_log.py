"""Offline SLAM on a CARMEN log, written as a result folder.

:func:`run_carmen_log` reads the log, runs :func:`pulslam.slam.offline.run_offline` and
writes (each file atomically):

* ``trajectory.tum`` — one pose per scan (TUM: ``t x y z qx qy qz qw``), stamped with the
  scan's log time when those stamps strictly increase, else with stamps synthesised from
  the scan order (rule in :mod:`pulslam.slam.stamps`; a :class:`StampWarning` says so once);
* ``stamps.csv`` — ``scan,log_stamp,written_stamp`` for every scan (the original stamps);
* ``map.pgm`` + ``map.yaml`` — the occupancy grid as a ROS map;
* ``graph.g2o`` — the pose graph (keyframes and constraints; for backends without a graph,
  the odometry chain of all scans);
* ``summary.json`` — ATE (aligned, :func:`pulslam.slam.metrics.ate_rmse`) and anchored, mean
  consecutive-keyframe errors for SLAM and for the noisy odometry over the same pairs,
  accepted and rejected loop closures (``closures``: one record each), degraded updates,
  the stamp check and run time; with ``scan_consistency``, how far each consecutive
  keyframe pair placed by the estimate and by the reference is from lining up
  (:mod:`pulslam.slam.scan_consistency`).
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from pulslam.atomic import write_json, write_text
from pulslam.config import PulslamConfig
from pulslam.errors import DataFormatError
from pulslam.interop.g2o import write_g2o_arrays
from pulslam.interop.tum import write_tum
from pulslam.slam.carmen import read_carmen
from pulslam.slam.log_variants import LogVariant
from pulslam.slam.offline import run_offline
from pulslam.slam.scan_consistency import pair_corrections
from pulslam.slam.stamps import StampWarning, format_stamps_csv


def run_carmen_log(
    log: Path,
    out: Path,
    *,
    backend: str,
    config: PulslamConfig,
    seed: int,
    odom_noise: tuple[float, float, float, float],
    max_scans: int | None = None,
    fov: float = math.pi,
    beam_step: float | None = None,
    variant: LogVariant | None = None,
    scan_consistency: bool = False,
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
        fov: the angle the ``FLASER`` beams cover, rad; ``beam_step``: the angle between
            them, rad (``None``: the log's parameter or the count rule,
            :mod:`pulslam.slam.carmen`). ``summary.json`` records the geometry used.
        variant: run a thinned log instead (:class:`~pulslam.slam.log_variants.LogVariant`:
            every k-th scan, a shorter or narrower laser; applied after ``max_scans``);
            recorded as ``variant``.
        scan_consistency: also check how scan-consistent the estimate and the log's
            reference are (:mod:`pulslam.slam.scan_consistency`, consecutive keyframe pairs;
            ``scan_consistency`` in the summary). Costs about as much again as the run.

    Returns:
        The summary written to ``summary.json``.
    """
    data = read_carmen(log, fov=fov, beam_step=beam_step)
    lasers = data.lasers if max_scans is None else data.lasers[:max_scans]
    if variant is not None:
        lasers = variant.apply(lasers)
    if len(lasers) < 2:
        kept = "" if variant is None or variant.every == 1 else f" every {variant.every}th"
        raise DataFormatError(f"{log}: need at least 2 FLASER or ROBOTLASER1 scans, found "
                              f"{len(lasers)}{kept}")
    run = run_offline(lasers, backend=backend, config=config.slam, seed=seed,
                      odom_noise=odom_noise)
    if run.stamps.synthesised:
        warnings.warn(run.stamps.describe(str(log)), StampWarning, stacklevel=2)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    slam = run.backend
    write_tum(out / "trajectory.tum", run.stamps.stamps, run.trajectory)
    write_text(out / "stamps.csv", format_stamps_csv(run.stamps))
    slam.grid.save_ros_map(out / "map")  # type: ignore[attr-defined]
    graph = getattr(slam, "pose_graph", None)
    if graph is not None and graph.edges:
        edges = graph.edges
        write_g2o_arrays(out / "graph.g2o", slam.keyframe_poses(),  # type: ignore[attr-defined]
                         [(e.i, e.j) for e in edges], np.array([e.delta for e in edges]),
                         np.array([e.information for e in edges]))
    else:
        info = np.array([np.diag(1.0 / s**2) for s in run.sigmas])
        write_g2o_arrays(out / "graph.g2o", run.trajectory,
                         [(k, k + 1) for k in range(len(run.increments))], run.increments, info)
    summary: dict[str, Any] = {
        "log": str(log),
        "backend": backend,
        "seed": seed,
        "odom_noise": list(odom_noise),
        "laser": _beam_geometry(lasers[0].scan.angles),
        **({} if variant is None or variant.is_identity else {"variant": variant.describe()}),
        **run.stats,
    }
    if scan_consistency:
        points = [las.scan.points() for las in lasers]
        summary["scan_consistency"] = {
            name: pair_corrections(poses, points, run.keyframe_rows,
                                   config.slam.matcher).summary()
            for name, poses in (("estimate", run.trajectory), ("reference", run.reference))}
    write_json(out / "summary.json", summary)
    return summary


def _beam_geometry(angles: np.ndarray) -> dict[str, float | int]:
    """The first scan's beams as read: count, first and last angle and step, degrees."""
    deg = np.degrees(np.asarray(angles, dtype=np.float64))
    step = float(deg[1] - deg[0]) if len(deg) > 1 else 0.0
    return {"beams": len(deg), "first_deg": round(float(deg[0]), 6),
            "last_deg": round(float(deg[-1]), 6), "step_deg": round(step, 6)}

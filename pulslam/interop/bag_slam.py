"""SLAM on a ROS bag: ``pulslam slam --bag`` (see :mod:`pulslam.interop.rosbag`)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pulslam.atomic import write_json
from pulslam.errors import DataFormatError
from pulslam.interop.bag_read import _topics_text, read_bag
from pulslam.interop.tum import write_tum
from pulslam.types import FloatArray

if TYPE_CHECKING:
    from pulslam.config import PulslamConfig

def run_bag_slam(
    bag: Path,
    out: Path,
    *,
    backend: str,
    config: PulslamConfig,
    scan_topic: str = "/scan",
    odom_topic: str = "/odom",
    max_dt: float = 0.1,
    truth_topic: str | None = "/ground_truth",
) -> dict[str, Any]:
    """``pulslam slam --bag``: run a SLAM backend over a bag and write the results to ``out``.

    The backend starts at the odometry pose of the first scan (so the map frame is the
    ``odom`` frame at that time) and then consumes every scan with the odometry since the
    previous one. Writes ``trajectory.tum`` (the backend's final trajectory, one pose per
    scan), ``odometry.tum`` (odometry at the scans), ``ground_truth.tum`` (when the bag has
    it), ``map.pgm`` + ``map.yaml`` (ROS ``map_server``, loadable by
    :func:`pulslam.sims.load_world`) and ``summary.json``, and returns the summary.
    """
    import inspect

    from pulslam.slam.base import make_backend

    start = time.perf_counter()
    ep = read_bag(bag, scan_topic=scan_topic, odom_topic=odom_topic, max_dt=max_dt,
                  truth_topic=truth_topic, noise=config.sim.robot.odometry)
    if backend == "oracle" and ep.truth is None:
        raise DataFormatError(f"{bag}: the oracle backend needs a ground-truth topic "
                              f"({truth_topic!r}); the bag has: {_topics_text(ep.topics)}")
    slam = make_backend(backend, config.slam)
    truth = ep.truth
    first = truth[0] if backend == "oracle" and truth is not None else ep.odom_poses[0]
    if "scan" in inspect.signature(slam.reset).parameters:
        slam.reset(first, scan=ep.scans[0])  # type: ignore[call-arg]
    else:
        slam.reset(first)
    read_s = time.perf_counter() - start
    degraded = 0
    for k in range(1, len(ep)):
        est = slam.update(ep.scans[k], ep.odometry[k],
                          None if truth is None else truth[k])
        degraded += int(est.degraded)
    trajectory = slam.trajectory()
    slam_s = time.perf_counter() - start - read_s
    out = Path(out)
    write_tum(out / "trajectory.tum", ep.stamps, trajectory)
    write_tum(out / "odometry.tum", ep.stamps, ep.odom_poses)
    files = ["trajectory.tum", "odometry.tum", "map.pgm", "map.yaml", "summary.json"]
    if truth is not None:
        write_tum(out / "ground_truth.tum", ep.stamps, truth)
        files.insert(2, "ground_truth.tum")
    slam.grid.save_ros_map(out / "map")
    summary: dict[str, Any] = {
        "bag": str(bag),
        "backend": backend,
        "scan_topic": scan_topic,
        "odom_topic": odom_topic,
        "scans": len(ep),
        "duration_s": float(ep.stamps[-1] - ep.stamps[0]),
        "final_pose": trajectory[-1].tolist(),
        "path_length_m": float(np.sum(np.linalg.norm(np.diff(trajectory[:, :2], axis=0),
                                                     axis=1))),
        "degraded_updates": degraded,
        "known_area_m2": float(slam.grid.known_area),
        "read_time_s": read_s,
        "slam_time_s": slam_s,
        "files": files,
    }
    if truth is not None:
        summary["ate_rmse_m"] = _rmse(trajectory, truth)
        summary["odometry_ate_rmse_m"] = _rmse(ep.odom_poses, truth)
    write_json(out / "summary.json", summary)
    return summary


def _rmse(a: FloatArray, b: FloatArray) -> float:
    d = a[:, :2] - b[:, :2]
    return float(np.sqrt(np.mean(np.sum(d * d, axis=1))))

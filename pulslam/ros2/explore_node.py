"""``pulslam_explore``: SLAM + an explorer on a robot's ``/scan`` and ``/odom``.

Subscribes ``scan`` (``sensor_msgs/LaserScan``) and ``odom`` (``nav_msgs/Odometry``);
publishes ``map`` (``nav_msgs/OccupancyGrid``, transient local, every ``map_period``),
``pulslam/pose`` (``PoseWithCovarianceStamped``, the SLAM pose and its marginal covariance),
``map → odom`` (see :class:`~pulslam.ros2.runtime.TransformOutput`), ``pulslam/status``
(``std_msgs/String`` holding one JSON object per step) and ``cmd_vel``
(``geometry_msgs/Twist``). Names are relative, so ``--ros-args -r``/namespaces apply.

One step per control period: the first scan at least ``0.75·control_period`` after the
previous step's is paired with the odometry at its stamp, mapped by the SLAM backend, and the
explorer's command is published. The robot is stopped (zero ``cmd_vel``) and the node ends
when the explorer is done (LSD stagnation for a policy, no frontier left, …), at
``max_time``, on an error it cannot step past, and on SIGINT/SIGTERM. While no step has been
made for ``watchdog_timeout`` seconds of wall time (scans or odometry stopped), a zero
``cmd_vel`` is published every ``watchdog_period``, and so it is after the end while the
node lingers (``exit_linger``). A bad message (a scan without beams or valid readings,
odometry going backwards in time) is logged, answered by a zero ``cmd_vel`` and skipped.
"""

from __future__ import annotations

import json
import math
import re
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseWithCovarianceStamped, Twist
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import LaserScan
from std_msgs.msg import String

from pulslam.config import PulslamConfig
from pulslam.errors import DataFormatError, PulslamError
from pulslam.observation import sample_beams
from pulslam.ros2 import messages
from pulslam.ros2.convert import (
    grid_to_map_fields,
    map_completeness,
    odometry_from_message,
    resample_scan,
    scan_from_message,
)
from pulslam.ros2.robot_run import OdometryBuffer, RobotRun, Site
from pulslam.ros2.runtime import (
    COMMAND_QOS,
    LATCHED_QOS,
    LATEST_SCAN_QOS,
    SENSOR_QOS,
    TransformOutput,
)
from pulslam.types import Scan

PARAMETERS: dict[str, Any] = {
    "control_period": 0.2,
    "watchdog_timeout": 0.5,
    "watchdog_period": 0.1,
    "map_period": 1.0,
    "max_time": 1000.0,
    "odom_max_dt": 0.1,
    "exit_linger": 1.0,
    "map_frame": "map",
    "odom_frame": "odom",
    "free_area": 0.0,
    "area_env": 0.0,
    "t_max": 0.0,
}
"""ROS parameters of the node and their defaults (``--ros-args -p name:=value``); the site
numbers default to the world's when ``--world`` is given (0 = unset)."""

LATE_STEP = 1.5
"""A step more than this many control periods after the previous one counts as late."""

PENDING_SCANS = 50
"""Scans kept while waiting for the odometry at their stamps (10 s of a 5 Hz lidar)."""

RECORDED_TOPICS = {
    "/scan": "sensor_msgs/msg/LaserScan",
    "/odom": "nav_msgs/msg/Odometry",
    "/cmd_vel": "geometry_msgs/msg/Twist",
    "/pulslam/pose": "geometry_msgs/msg/PoseWithCovarianceStamped",
}
"""What ``--record`` stores: the scans and odometry received, the commands and poses sent."""


@dataclass
class ExploreStatus:
    """What ``pulslam/status`` carries (JSON), and the node's final summary."""

    method: str
    backend: str
    site: str
    steps: int = 0
    time_s: float = 0.0
    known_area_m2: float = 0.0
    coverage: float = 0.0
    completeness: float | None = None
    d_opt: float = 0.0
    slam_status: str = "waiting"
    lsd: dict[str, bool] = field(default_factory=lambda: {"lidar_static": False,
                                                           "map_stagnation": False})
    command: tuple[float, float] = (0.0, 0.0)
    termination_reason: str | None = None
    errors: int = 0
    scans: int = 0
    late_steps: int = 0

    def to_json(self) -> str:
        """One JSON object."""
        return json.dumps(self.__dict__)


class ExploreNode(Node):
    """The exploring node (see the module notes).

    Args:
        config: the root config (``sim.lidar``: the explorers' scan layout; ``lsd``).
        backend: a SLAM backend built from ``config.slam``.
        method, backend_name: labels for the status.
        world: a known floor plan (simulation), for completeness and the site numbers; on a
            robot ``None``, and the site comes from the parameters.
        node_name: the ROS node name.
        context: an ``rclpy`` context (default: the global one).
    """

    def __init__(self, config: PulslamConfig, backend: Any, method: str, backend_name: str,
                 world: Any = None, node_name: str = "pulslam_explore",
                 context: Any = None) -> None:
        super().__init__(node_name, context=context)
        for name, default in PARAMETERS.items():
            self.declare_parameter(name, default)
        p = {name: self.get_parameter(name).value for name in PARAMETERS}
        self.params = p
        self.config = config
        self.site = _site(world, p)
        self.dt = _positive(p, "control_period")
        self.run = RobotRun(backend, self.site, config, self.dt)
        self.explorer: Any = None
        self.status = ExploreStatus(method, backend_name, self.site.name)
        self.done = False
        self._world_free = (None if world is None else
                            world.cell_to_world(np.argwhere(world.free_mask)))
        self._odom = OdometryBuffer(max_dt=_positive(p, "odom_max_dt"))
        self._pending: deque[Scan] = deque(maxlen=PENDING_SCANS)
        self._prev_odom_stamp: float | None = None
        self._lsd: Any = None
        self._last_v = 0.0
        self._last_step_wall = time.monotonic()
        self._stale = False
        self.recorder: Any = None
        self._logged: dict[str, float] = {}
        self.cmd_pub = self.create_publisher(Twist, "cmd_vel", COMMAND_QOS)
        self.map_pub = self.create_publisher(OccupancyGrid, "map", LATCHED_QOS)
        self.pose_pub = self.create_publisher(PoseWithCovarianceStamped,
                                              "pulslam/pose", COMMAND_QOS)
        self.status_pub = self.create_publisher(String, "pulslam/status", COMMAND_QOS)
        self.tf = TransformOutput(self, "pulslam/map_to_odom")
        self.create_subscription(LaserScan, "scan", self._on_scan, LATEST_SCAN_QOS)
        self.create_subscription(Odometry, "odom", self._on_odom, SENSOR_QOS)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(_positive(p, "watchdog_period"), self._watchdog, clock=steady)
        self.create_timer(_positive(p, "map_period"), self.publish_map, clock=steady)

    # ------------------------------------------------------------------------------- setup
    def set_explorer(self, explorer: Any) -> None:
        """The explorer to drive (``reset(run)`` is called at the first scan)."""
        self.explorer = explorer

    def fail(self, err: BaseException) -> None:
        """Log ``err``, stop the robot and end the node (reason ``"error"``)."""
        self.get_logger().error(str(err))
        self.status.errors += 1
        self.finish("error")

    def finish(self, reason: str) -> None:
        """Stop the robot, publish the final map and status, and mark the node done."""
        self.stop_robot()
        if self.done:
            return
        self.done = True
        self.status.termination_reason = reason
        self.status.command = (0.0, 0.0)
        self.publish_map()
        self.status_pub.publish(String(data=self.status.to_json()))
        self.get_logger().info(f"exploration ended: {reason} after {self.status.time_s:.1f} s, "
                               f"known area {self.status.known_area_m2:.2f} m²")

    def stop_robot(self) -> None:
        """Publish a zero ``cmd_vel``."""
        self.cmd_pub.publish(messages.twist())

    # ------------------------------------------------------------------------- callbacks
    def _reject(self, err: PulslamError) -> None:
        """Log a bad message (the same kind at most once a second), stop the robot."""
        self.status.errors += 1
        kind = re.sub(r"[-+]?\d+(\.\d+)?(e[-+]?\d+)?", "#", str(err))  # numbers aside
        now = time.monotonic()
        if now - self._logged.get(kind, -math.inf) >= 1.0:
            self._logged[kind] = now
            self.get_logger().error(str(err))
        self.stop_robot()

    def _late(self, gap: float) -> None:
        """Count a step that came ``gap`` s after the previous one; warn now and then: the
        methods were built and trained for one step per control period."""
        self.status.late_steps += 1
        now = time.monotonic()
        if now - self._logged.get("late", -math.inf) >= 5.0:
            self._logged["late"] = now
            self.get_logger().warn(
                f"step {gap:.2f} s after the previous one (control_period {self.dt:g} s; "
                f"{self.status.late_steps} late steps so far): the node cannot keep up with "
                "the robot's time; on a busy machine, slow the robot or the simulator down")

    def _on_scan(self, msg: LaserScan) -> None:
        if self.done:
            return
        self.status.scans += 1
        if self.recorder is not None:
            self.recorder.write("/scan", msg)
        try:
            scan = scan_from_message(msg)
        except DataFormatError as err:
            self._reject(err)
            return
        if self.run.started and scan.time - self.run.last.stamp < 0.75 * self.dt:
            if scan.time < self.run.last.stamp:
                self._reject(DataFormatError(
                    f"LaserScan at t={scan.time:.3f} s is older than the last step's "
                    f"(t={self.run.last.stamp:.3f} s): scans went backwards in time; skipped"))
            return
        self._pending.append(scan)
        self._process()

    def _on_odom(self, msg: Odometry) -> None:
        if self.done:
            return
        if self.recorder is not None:
            self.recorder.write("/odom", msg)
        try:
            stamp, pose, twist_cov = odometry_from_message(msg)
            self._odom.add(stamp, pose, twist_cov)
        except DataFormatError as err:
            self._reject(err)
            return
        self._process()

    def _watchdog(self) -> None:
        if self.done:  # lingering after the end: a subscriber discovered late gets the stop
            self.stop_robot()
            return
        idle = time.monotonic() - self._last_step_wall
        if idle > float(self.params["watchdog_timeout"]):
            if not self._stale:
                self.get_logger().warn(f"no step for {idle:.2f} s (scans or odometry "
                                       "stopped): stopping the robot")
            self._stale = True
            self.stop_robot()

    # ----------------------------------------------------------------------------- steps
    def _process(self) -> None:
        """Step with the newest pending scan whose odometry has arrived.

        Scans wait here rather than one replacing the other: on a node that cannot keep up,
        odometry lags behind the (newest) scans, and a scan would never meet its odometry.
        Scans older than the one stepped with are dropped.
        """
        for i in range(len(self._pending) - 1, -1, -1):
            scan = self._pending[i]
            try:
                odom_pose = self._odom.pose_at(scan.time)
            except DataFormatError as err:  # this scan and older ones predate the odometry
                for _ in range(i + 1):
                    self._pending.popleft()
                self._reject(err)
                return
            if odom_pose is not None:
                break
        else:
            return  # no pending scan has its odometry yet
        for _ in range(i + 1):
            self._pending.popleft()
        try:
            self._step(scan, odom_pose)
        except PulslamError as err:
            self.fail(err)
        except Exception as err:  # a bug must still stop the robot, not leave it driving
            self.get_logger().error(f"{type(err).__name__} while stepping: {err}")
            self.fail(err)
        # the scans still waiting must be a control period later than this step's
        last = self.run.last.stamp if self.run.started else -math.inf
        while self._pending and self._pending[0].time - last < 0.75 * self.dt:
            self._pending.popleft()

    def _step(self, sensor: Scan, odom_pose: np.ndarray) -> None:
        lid = self.config.sim.lidar
        below = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}[lid.below_min]
        scan = resample_scan(sensor, lid.n_beams, lid.angle_min, lid.range_min,
                             lid.range_max, below)
        if not self.run.started:
            report = self.run.start(sensor, scan, odom_pose)
            from pulslam.stagnation import LSD

            self._lsd = LSD.from_config(self.config.lsd, self.site, self.dt)
            if self.explorer is not None:
                self.explorer.reset(self.run)
        else:
            gap = sensor.time - self.run.last.stamp
            if gap > LATE_STEP * self.dt:
                self._late(gap)
            report = self.run.update(sensor, scan, odom_pose,
                                     self._odom.twist_covariance() * gap * gap)
            reason = self._lsd.update(
                sample_beams(scan.ranges, self.config.env.n_beams, "uniform", lid.range_max),
                report.delta_area, gap, self._last_v)
            if reason is not None:
                self.status.lsd[reason] = True
        self._last_step_wall = time.monotonic()
        self._stale = False
        self._update_status(report)
        self._publish_pose(report)
        if self.explorer is None:
            return
        if report.time >= float(self.params["max_time"]):
            self.finish("timeout")
            return
        cmd = self.explorer.command(self.run)
        if cmd is None:
            self.finish(getattr(self.explorer, "termination_reason", None) or "finished")
            return
        v, omega = float(cmd[0]), float(cmd[1])
        if not (math.isfinite(v) and math.isfinite(omega)):
            self.fail(PulslamError(f"explorer returned a non-finite command {cmd!r}"))
            return
        self._last_v = v
        self.status.command = (v, omega)
        twist = messages.twist(v, omega)
        self.cmd_pub.publish(twist)
        if self.recorder is not None:
            self.recorder.write("/cmd_vel", twist, report.stamp)
        self.status_pub.publish(String(data=self.status.to_json()))

    def _update_status(self, report: Any) -> None:
        s = self.status
        s.steps, s.time_s = int(report.step), float(report.time)
        s.known_area_m2, s.coverage = self.run.known_area, float(report.coverage)
        s.d_opt, s.slam_status = float(report.d_opt), str(report.estimate.status)

    def completeness(self) -> float | None:
        """Share of the known floor plan's free cells the SLAM map knows (``None`` without
        a floor plan: on a robot the node reports the known area instead)."""
        if self._world_free is None or not self.run.started:
            return None
        f = grid_to_map_fields(self.run.grid)
        return map_completeness(f["data"], f["width"], f["height"], f["resolution"],
                                f["origin"], self._world_free,
                                self.config.metrics.completeness)

    def _publish_pose(self, report: Any) -> None:
        frame = str(self.params["map_frame"])
        est = report.estimate
        pose = messages.pose_with_covariance(est.pose, est.covariance, report.stamp, frame)
        self.pose_pub.publish(pose)
        if self.recorder is not None:
            self.recorder.write("/pulslam/pose", pose)
        self.tf.send(messages.transform(frame, str(self.params["odom_frame"]),
                                        self.run.map_to_odom(), report.stamp))

    def publish_map(self) -> None:
        """Publish the SLAM map (once the first scan is mapped)."""
        if self.run.started:
            self.map_pub.publish(messages.occupancy_grid(
                self.run.grid, self.run.last.stamp, str(self.params["map_frame"])))
            self.status.completeness = self.completeness()

    def write_results(self, out: Path) -> None:
        """``summary.json`` (the final status) and ``map.pgm`` + ``map.yaml`` into ``out``."""
        from pulslam.atomic import write_json

        out.mkdir(parents=True, exist_ok=True)
        write_json(out / "summary.json", dict(self.status.__dict__))
        if self.run.started:
            self.run.grid.save_ros_map(out / "map")


def _positive(params: dict[str, Any], name: str) -> float:
    value = float(params[name])
    if not (math.isfinite(value) and value > 0):
        raise PulslamError(f"ROS parameter {name} must be a positive number, got {value!r}")
    return value


def _site(world: Any, params: dict[str, Any]) -> Site:
    """The site from the parameters, each unset (0) one from ``world``."""
    base = Site.from_world(world) if world is not None else None
    values = {}
    for name in ("free_area", "area_env", "t_max"):
        value = float(params[name])
        if value <= 0 and base is not None:
            value = float(getattr(base, name))
        if not (math.isfinite(value) and value > 0):
            raise PulslamError(
                f"ROS parameter {name} must be a positive number (m² / s) when no --world "
                f"is given, got {params[name]!r}; e.g. --ros-args -p free_area:=60.0 "
                "-p area_env:=60.0 -p t_max:=200.0")
        values[name] = value
    return Site(base.name if base is not None else "robot", **values)

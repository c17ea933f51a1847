"""Fixtures of the ROS 2 tests: nodes in separate processes over real DDS, one domain per test.

Each test gets a ``ROS_DOMAIN_ID`` that no other pulslam test on this machine holds (a lock
file per domain) and discovery limited to this machine, starts the ``pulslam ros2`` commands
as subprocesses (always killed at teardown) and watches their topics from a probe node in the
test process. Tests skip with the reason when the ``ros2`` extra is not installed.
"""

from __future__ import annotations

import fcntl
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]


def ros_available() -> str | None:
    """``None`` when rclpy and the message packages import, else the reason."""
    try:
        from pulslam.ros2 import require_ros

        require_ros()
    except ImportError as err:
        return str(err)
    return None


STARTUP_TIMEOUT = 300.0
"""Wall seconds a ``pulslam ros2`` command may take to start and be discovered (its imports
alone take minutes on a machine busy with other work); no test times this part."""

DDS_DOMAINS = range(1, 101)
"""Domains of the DDS tests (ids up to 101 keep Fast DDS's ports below Linux's ephemeral
range); the lockstep tests, which need no discovery, use 101–200."""


@contextmanager
def reserved_domain(domains: range = DDS_DOMAINS) -> Iterator[int]:
    """A random domain of ``domains`` that no other process on this machine has reserved,
    held (a lock file per domain) until the block ends, so that tests running at once in
    other checkouts never share a domain."""
    ids = list(domains)
    random.SystemRandom().shuffle(ids)
    for domain in ids:
        with open(Path(tempfile.gettempdir()) / f"pulslam-ros-domain-{domain}.lock", "w") as fh:
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                continue
            yield domain
            return
    raise RuntimeError(f"every ROS domain in {domains} is reserved by another process")


def _default_sigint() -> None:
    """In the child before exec: SIGINT back to its default. A disposition of "ignore" left
    in the test process by another library is inherited and would hide Ctrl-C from the node."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


class Processes:
    """``pulslam`` subprocesses of one test, in one ROS domain."""

    def __init__(self, tmp_path: Path, domain: int) -> None:
        self.tmp_path = tmp_path
        self.domain = domain
        self.env = dict(os.environ, ROS_DOMAIN_ID=str(domain),
                        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                        PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""),
                        PYTHONUNBUFFERED="1", RCUTILS_COLORIZED_OUTPUT="0")
        self.env.pop("ROS_LOCALHOST_ONLY", None)  # deprecated since Jazzy: the range replaces it
        self.started: list[tuple[subprocess.Popen[bytes], Path]] = []

    def start(self, *args: str) -> subprocess.Popen[bytes]:
        """Start ``pulslam ARGS``; its stdout + stderr go to a log file."""
        log = self.tmp_path / f"proc{len(self.started)}.log"
        with open(log, "wb") as fh:
            proc = subprocess.Popen(
                [sys.executable, "-c", "from pulslam.cli import main; main()", *args],
                stdout=fh, stderr=subprocess.STDOUT, env=self.env, cwd=self.tmp_path,
                preexec_fn=_default_sigint)
        self.started.append((proc, log))
        return proc

    def log(self, proc: subprocess.Popen[bytes]) -> str:
        """What ``proc`` printed so far."""
        for p, log in self.started:
            if p is proc:
                return log.read_text(errors="replace")
        raise KeyError(proc)

    def stop_all(self) -> None:
        for proc, _ in self.started:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        deadline = time.monotonic() + 5.0
        for proc, _ in self.started:
            try:
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=5.0)


class Probe:
    """A test node subscribing to the explore node's outputs (and publishing test input)."""

    def __init__(self, domain: int) -> None:
        import rclpy
        from geometry_msgs.msg import PoseWithCovarianceStamped, Twist
        from nav_msgs.msg import OccupancyGrid
        from rclpy.executors import SingleThreadedExecutor
        from sensor_msgs.msg import LaserScan
        from std_msgs.msg import String

        from pulslam.ros2.runtime import COMMAND_QOS, LATCHED_QOS

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node("pulslam_test_probe", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.cmds: list[tuple[float, float, float]] = []  # (wall time, v, ω)
        self.scans: list[float] = []  # wall times
        self.maps: list[Any] = []
        self.status: list[str] = []
        self.pose_stamps: list[Any] = []  # header stamps of /pulslam/pose, one per step
        # reliable subscriptions (the nodes publish these reliably): once matched, nothing
        # is lost to a busy machine, so "the last scan" is the last one the sim sent
        self.subscriptions = {
            "/cmd_vel": self.node.create_subscription(Twist, "/cmd_vel", self._on_cmd,
                                                      COMMAND_QOS),
            "/map": self.node.create_subscription(OccupancyGrid, "/map", self.maps.append,
                                                  LATCHED_QOS),
            "/pulslam/status": self.node.create_subscription(
                String, "/pulslam/status", lambda m: self.status.append(m.data), COMMAND_QOS),
            "/pulslam/pose": self.node.create_subscription(
                PoseWithCovarianceStamped, "/pulslam/pose",
                lambda m: self.pose_stamps.append(m.header.stamp), COMMAND_QOS),
            "/scan": self.node.create_subscription(
                LaserScan, "/scan", lambda m: self.scans.append(time.monotonic()), COMMAND_QOS),
        }

    def _on_cmd(self, msg: Any) -> None:
        self.cmds.append((time.monotonic(), float(msg.linear.x), float(msg.angular.z)))

    def spin_until(self, done: Callable[[], bool], timeout: float) -> bool:
        """Process messages until ``done()`` or ``timeout`` wall seconds; return ``done()``."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if done():
                return True
            self.executor.spin_once(timeout_sec=0.05)
        return done()

    def matched(self, topic: str, publishers: int = 1) -> bool:
        """Whether the probe's subscription to ``topic`` is matched with ``publishers``."""
        return self.subscriptions[topic].get_publisher_count() >= publishers

    def wait_matched(self, topic: str, publishers: int = 1,
                     timeout: float = STARTUP_TIMEOUT) -> bool:
        """Spin until DDS discovery matched ``publishers`` publishers of ``topic``."""
        return self.spin_until(lambda: self.matched(topic, publishers), timeout)

    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def ros_domain(tmp_path: Path, monkeypatch: pytest.MonkeyPatch
               ) -> Iterator[tuple[Processes, Probe]]:
    """Subprocess launcher + probe node sharing a random ROS domain; all stopped afterwards."""
    reason = ros_available()
    if reason is not None:
        pytest.skip(f"ROS 2 not installed (pip install 'pulslam[ros2]'): {reason}")
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.delenv("ROS_LOCALHOST_ONLY", raising=False)
    with reserved_domain() as domain:
        procs = Processes(tmp_path, domain)
        probe = Probe(domain)
        try:
            yield procs, probe
        finally:
            procs.stop_all()
            probe.close()

"""Recording a node's topics to a ROS 2 bag through ``rosbags`` (no ``ros2 bag`` needed).

Messages are stored as the CDR bytes ``rclpy`` serialises, stamped with their header time
(the receive time for messages without a header). The bag is written under a temporary name
beside ``path`` and renamed when closed, so an interrupted node never leaves a half-written
bag at ``path``. ``pulslam slam --bag PATH`` reads it back.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

from rclpy.serialization import serialize_message

from pulslam.errors import InvalidArgumentError, ResultsError


class BagRecorder:
    """Writes chosen topics to a ROS 2 bag (sqlite3 storage, metadata version 8).

    Args:
        path: the bag folder to create; must not exist unless ``force``.
        topics: ``{topic: ROS type name}``, e.g. ``{"/scan": "sensor_msgs/msg/LaserScan"}``.
        force: replace an existing bag at ``path`` when closing.
    """

    def __init__(self, path: str | Path, topics: dict[str, str], force: bool = False) -> None:
        from rosbags.rosbag2 import Writer
        from rosbags.typesys import Stores, get_typestore

        self.path = Path(path)
        if self.path.suffix == ".bag":
            raise InvalidArgumentError(
                f"{self.path}: a ROS 2 bag is a folder; readers take a name ending in .bag for "
                "a ROS 1 bag file, so choose a name without it")
        if self.path.exists() and not force:
            raise ResultsError(f"{self.path}: exists; pass --force to overwrite")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._tmp_dir = Path(tempfile.mkdtemp(prefix=f".{self.path.name}.",
                                              dir=self.path.parent))
        self._writer = Writer(self._tmp_dir / self.path.name, version=8)
        self._writer.open()
        store = get_typestore(Stores.ROS2_HUMBLE)
        self._connections = {topic: self._writer.add_connection(topic, msgtype, typestore=store)
                             for topic, msgtype in topics.items()}
        self.counts = dict.fromkeys(topics, 0)
        self._closed = False

    def write(self, topic: str, msg: Any, stamp: float | None = None) -> None:
        """Store one message of a topic given at construction, at ``stamp`` seconds (default:
        its header stamp, else the wall clock)."""
        if self._closed:
            return
        header = getattr(msg, "header", None)
        if stamp is not None:
            ns = round(stamp * 1e9)
        elif header is not None:
            ns = int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)
        else:
            ns = time.time_ns()
        self._writer.write(self._connections[topic], ns, serialize_message(msg))
        self.counts[topic] += 1

    def close(self) -> Path:
        """Finish the bag and move it to ``path``; return ``path``."""
        if self._closed:
            return self.path
        self._closed = True
        try:
            self._writer.close()
            if self.path.exists():
                shutil.rmtree(self.path) if self.path.is_dir() else self.path.unlink()
            (self._tmp_dir / self.path.name).rename(self.path)
        finally:
            shutil.rmtree(self._tmp_dir, ignore_errors=True)
        return self.path

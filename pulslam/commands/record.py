"""``pulslam record``: drive a simulated robot and write the episode as a ROS bag.

The bag holds ``/scan`` (sensor_msgs/msg/LaserScan), ``/odom`` (nav_msgs/msg/Odometry,
dead-reckoned, odom frame = world frame at the start) and ``/ground_truth``
(nav_msgs/msg/Odometry, the true pose); see :mod:`pulslam.interop.rosbag`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from pulslam.commands._common import parse_start
from pulslam.errors import InvalidArgumentError, ResultsError


def record(
    world: Annotated[str, typer.Option("--world", help="built-in world name or world file")],
    out: Annotated[Path, typer.Option("--out", help="bag to write (ROS 2: a folder)")],
    steps: Annotated[int | None, typer.Option("--steps", help="simulator steps")] = None,
    max_time: Annotated[
        float | None, typer.Option("--max-time", help="simulated seconds (instead of --steps)")
    ] = None,
    seed: Annotated[int, typer.Option(help="seed of the simulator and the behaviour")] = 0,
    start: Annotated[str | None, typer.Option(help="start pose x,y,theta (m, m, rad)")] = None,
    policy: Annotated[
        str, typer.Option(help="driving behaviour: wander | random | frontier | rrt")
    ] = "wander",
    fmt: Annotated[
        str, typer.Option("--format", help="ros2 (sqlite3) | ros2-mcap | ros1")
    ] = "ros2",
    config: Annotated[Path | None, typer.Option(help="YAML config file")] = None,
    set_: Annotated[
        list[str] | None, typer.Option("--set", help="config override key=value")
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="overwrite an existing bag")] = False,
) -> None:
    """Record a simulated episode in WORLD as a ROS bag with /scan, /odom and /ground_truth."""
    from pulslam.config import load_config
    from pulslam.interop.recording import POLICIES, simulate_episode
    from pulslam.interop.rosbag import BAG_FORMATS, write_episode_bag
    from pulslam.sims import load_world

    if (steps is None) == (max_time is None):
        raise InvalidArgumentError("give exactly one of --steps N or --max-time S")
    if policy not in POLICIES:
        raise InvalidArgumentError(f"--policy {policy!r}: expected one of "
                                   f"{', '.join(POLICIES)}")
    if fmt not in BAG_FORMATS:
        raise InvalidArgumentError(f"--format {fmt!r}: expected one of {', '.join(BAG_FORMATS)}")
    if out.exists() and not force:
        raise ResultsError(f"--out {out}: exists; pass --force to overwrite")
    cfg = load_config(config, tuple(set_ or ()))
    if max_time is not None:
        if not (max_time > 0 and math.isfinite(max_time)):
            raise InvalidArgumentError(f"--max-time {max_time!r}: must be > 0 s")
        n_steps = math.ceil(max_time / cfg.sim.dt - 1e-9)
    else:
        assert steps is not None
        n_steps = steps
    if n_steps < 1:
        raise InvalidArgumentError(f"--steps {n_steps}: need at least 1")
    w = load_world(world)
    episode = simulate_episode(w, n_steps=n_steps, seed=seed, start=parse_start(start),
                               policy=policy, config=cfg.sim)
    path = write_episode_bag(out, episode, fmt=fmt, force=force)  # type: ignore[arg-type]

    import numpy as np

    truth = np.array([s.true_pose for s in episode])
    table = Table(title=f"pulslam record → {path}")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    rows = {
        "world": w.name,
        "policy": policy,
        "format": fmt,
        "steps": f"{len(episode) - 1}" + ("" if len(episode) - 1 == n_steps
                                            else f" of {n_steps} (explorer done)"),
        "simulated time s": f"{episode[-1].time:.1f}",
        "distance m": f"{np.sum(np.linalg.norm(np.diff(truth[:, :2], axis=0), axis=1)):.2f}",
        "collisions": str(sum(int(s.collided) for s in episode)),
        "topics": "/scan, /odom, /ground_truth",
    }
    for key, value in rows.items():
        table.add_row(key, value)
    Console().print(table)


def register(app: typer.Typer) -> None:
    """Add ``pulslam record`` to ``app``."""
    app.command("record")(record)

"""``pulslam ros2 explore`` and ``pulslam ros2 sim``: pulslam on ROS 2 topics (extra ``ros2``).

Arguments after ``--ros-args`` go to ROS unchanged (parameters ``-p name:=value``,
remapping ``-r /scan:=/base_scan``, ``-p use_sim_time:=true``).
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer

from pulslam.commands._common import parse_start
from pulslam.errors import InvalidArgumentError, PulslamError, UnknownNameError

ros2_app = typer.Typer(
    name="ros2",
    help="Run pulslam's SLAM and explorers on ROS 2 topics (needs the ros2 extra).",
    no_args_is_help=True,
)
_ROS_ARGS = {"allow_extra_args": True, "ignore_unknown_options": True}


def _ros_args(ctx: typer.Context) -> list[str]:
    args = list(ctx.args)
    if args and "--ros-args" not in args:
        raise InvalidArgumentError(f"unexpected arguments {args}; ROS arguments go after "
                                   "--ros-args (e.g. --ros-args -p watchdog_timeout:=0.5)")
    return args


def _check_method(method: str, policy: str | None) -> None:
    from pulslam.evaluate import METHODS

    if method not in METHODS:
        raise UnknownNameError(f"--method {method!r}: choose one of {', '.join(METHODS)}")
    if policy is not None and METHODS[method][0] != "policy":
        raise InvalidArgumentError(f"--policy applies to pul and dasl, not {method!r}")


@ros2_app.command("explore", context_settings=_ROS_ARGS)
def explore(
    ctx: typer.Context,
    method: Annotated[str, typer.Option(help="pul | dasl | frontier | rrt")] = "pul",
    backend: Annotated[str, typer.Option(help="SLAM backend: gtsam | odometry")] = "gtsam",
    policy: Annotated[
        str | None, typer.Option(help="pul/dasl model: a shipped name, run folder or .zip")
    ] = None,
    world: Annotated[
        str | None,
        typer.Option(help="known floor plan (simulation): completeness + LSD's A_env, T_max"),
    ] = None,
    seed: Annotated[int, typer.Option(help="seed of the explorer (RRT sampling)")] = 0,
    config: Annotated[Path | None, typer.Option(help="YAML config file")] = None,
    set_: Annotated[
        list[str] | None, typer.Option("--set", help="config override key=value")
    ] = None,
    record: Annotated[
        Path | None, typer.Option(help="record scans, odometry, commands, poses to this bag")
    ] = None,
    out: Annotated[
        Path | None, typer.Option(help="write summary.json + map.pgm/yaml here at the end")
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="overwrite --record / --out")] = False,
) -> None:
    """Explore with a robot's /scan and /odom: publish /map, /pulslam/pose, map→odom,
    /pulslam/status and /cmd_vel until the method stops (or Ctrl-C)."""
    from pulslam.config import load_config
    from pulslam.ros2 import require_ros

    ros_args = _ros_args(ctx)
    _check_method(method, policy)
    cfg = load_config(config, tuple(set_ or ()))
    if out is not None and (out / "summary.json").exists() and not force:
        raise InvalidArgumentError(f"--out {out}: already holds summary.json; pass --force")
    # A bad command line is refused before the ROS check, with or without ROS installed.
    if backend == "oracle":
        raise InvalidArgumentError("--backend oracle needs the simulator's true pose, which a "
                                   "ROS topic does not carry; use gtsam or odometry")
    require_ros()
    from pulslam.sims import load_world
    from pulslam.slam.base import make_backend

    floor_plan = load_world(world) if world is not None else None
    slam = make_backend(backend, cfg.slam)
    summary = run_explore_node(cfg, slam, method, backend, policy, seed, floor_plan,
                               ros_args, record, force)
    if out is not None:
        summary["node"].write_results(out)
    status = summary["status"]
    print(f"pulslam ros2 explore: {status.termination_reason} after {status.time_s:.1f} s, "
          f"{status.steps} steps, known area {status.known_area_m2:.2f} m²"
          + (f", completeness {status.completeness:.3f}" if status.completeness is not None
             else ""))
    if status.termination_reason == "error":
        raise PulslamError(summary["error"])


@contextmanager
def _sigint_as_flag() -> Iterator[list[int]]:
    """SIGINT appends to the yielded list instead of raising KeyboardInterrupt.

    A KeyboardInterrupt raised while rclpy is inside its C++ layer (taking a message) comes
    out as an unrelated ``RuntimeError``; the spin loop checks the flag between spins instead.
    """
    received: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: received.append(signum))
    try:
        yield received
    finally:
        signal.signal(signal.SIGINT, previous)


def run_explore_node(cfg: Any, slam: Any, method: str, backend: str, policy: str | None,
                     seed: int, world: Any, ros_args: list[str], record: Path | None,
                     force: bool) -> dict[str, Any]:
    """Run the explore node until it ends; return its final status, node and first error."""
    import rclpy

    from pulslam.evaluate import make_method_explorer
    from pulslam.ros2.explore_node import RECORDED_TOPICS, ExploreNode
    from pulslam.ros2.recorder import BagRecorder
    from pulslam.ros2.runtime import ros_context, spin_for

    with ros_context(ros_args):
        node = ExploreNode(cfg, slam, method, backend, world=world)
        error = ""
        try:
            try:
                node.set_explorer(make_method_explorer(method, cfg, seed=seed, model=policy))
            except PulslamError as err:  # e.g. a policy file that is not one
                error = str(err)
                node.fail(err)
            if record is not None and not node.done:
                node.recorder = BagRecorder(record, RECORDED_TOPICS, force=force)
            with _sigint_as_flag() as interrupted:
                while rclpy.ok() and not node.done and not interrupted:
                    rclpy.spin_once(node, timeout_sec=0.05)
            if interrupted:
                raise KeyboardInterrupt
            # Linger: the last zero command and the latched map reach late subscribers.
            spin_for(node, float(node.params["exit_linger"]))
            node.stop_robot()
            spin_for(node, 0.1)
        except KeyboardInterrupt:
            node.finish("interrupted")
            spin_for(node, 0.3)
            node.stop_robot()
            spin_for(node, 0.1)
            raise
        finally:
            if node.recorder is not None:
                path = node.recorder.close()
                print(f"pulslam ros2 explore: recorded {node.recorder.counts} to {path}",
                      file=sys.stderr)
        return {"status": node.status, "node": node, "error": error or "explorer failed"}


@ros2_app.command("sim", context_settings=_ROS_ARGS)
def sim(
    ctx: typer.Context,
    world: Annotated[str, typer.Option(help="built-in world name or world file")] = "env2",
    rate: Annotated[float, typer.Option(help="simulated seconds per wall second")] = 1.0,
    seed: Annotated[int, typer.Option(help="seed of the sensor and odometry noise")] = 0,
    start: Annotated[str | None, typer.Option(help="start pose x,y,theta (m, m, rad)")] = None,
    max_time: Annotated[
        float | None, typer.Option("--max-time", help="end after this many simulated s")
    ] = None,
    config: Annotated[Path | None, typer.Option(help="YAML config file")] = None,
    set_: Annotated[
        list[str] | None, typer.Option("--set", help="config override, e.g. sim.faults…")
    ] = None,
) -> None:
    """Simulate a TurtleBot3 Burger in WORLD: publish /scan, /odom, odom→base_footprint,
    /clock, /ground_truth; drive with /cmd_vel."""
    from pulslam.config import load_config
    from pulslam.ros2 import require_ros

    ros_args = _ros_args(ctx)
    if not (rate > 0 and rate < float("inf")):
        raise InvalidArgumentError(f"--rate {rate!r}: must be a positive number")
    cfg = load_config(config, tuple(set_ or ()))
    start_pose = parse_start(start)
    require_ros()
    from pulslam.ros2.runtime import ros_context
    from pulslam.ros2.sim_node import SimNode, run_sim
    from pulslam.sims import Simulator, load_world

    simulator = Simulator(load_world(world), cfg.sim, seed=seed)
    with ros_context(ros_args):
        node = SimNode(simulator, rate=rate, start=start_pose)
        run_sim(node, max_time)
    print(f"pulslam ros2 sim: {node.time:.1f} s simulated, {node.collisions} collision steps")


def register(app: typer.Typer) -> None:
    """Add ``pulslam ros2 …`` to ``app``."""
    app.add_typer(ros2_app)

"""Simulator: seeded determinism, scan geometry and noise, faults, bad commands."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pulslam.errors import InvalidArgumentError
from pulslam.sims import Simulator
from pulslam.sims.config import (
    LidarConfig,
    LidarFaultConfig,
    OdometryNoiseConfig,
    RobotConfig,
    SimConfig,
    SlipConfig,
)

EXACT_ROBOT = RobotConfig(odometry=OdometryNoiseConfig(alpha1=0, alpha2=0, alpha3=0, alpha4=0))
COMMANDS = [(0.2, 0.0)] * 20 + [(0.0, 0.8)] * 10 + [(0.15, -0.3)] * 40 + [(0.22, 0.5)] * 30


def run(world, seed, commands=COMMANDS, config=None):
    sim = Simulator(world, config, seed=seed)
    outs = [sim.reset()]
    outs += [sim.step(v, w) for v, w in commands]
    return outs


def same(a, b) -> bool:
    return (np.array_equal(a.scan.ranges, b.scan.ranges, equal_nan=True)
            and np.array_equal(a.odometry.delta, b.odometry.delta)
            and np.array_equal(a.odometry.covariance, b.odometry.covariance)
            and np.array_equal(a.true_pose, b.true_pose) and a.collided == b.collided
            and a.time == b.time)


def test_same_seed_gives_identical_runs(builtin_worlds) -> None:
    world = builtin_worlds["env2"]
    a, b = run(world, 7), run(world, 7)
    assert all(same(x, y) for x, y in zip(a, b, strict=True))
    c = run(world, 8)
    assert not np.array_equal(a[-1].scan.ranges, c[-1].scan.ranges, equal_nan=True)
    # reset(seed=…) reseeds: a reused simulator replays the run
    sim = Simulator(world, seed=123)
    sim.reset()
    for v, w in COMMANDS[:30]:
        sim.step(v, w)
    replay = [sim.reset(seed=7)] + [sim.step(v, w) for v, w in COMMANDS]
    assert all(same(x, y) for x, y in zip(a, replay, strict=True))


def test_scan_is_in_the_robot_frame(room) -> None:
    cfg = SimConfig(robot=EXACT_ROBOT, lidar=LidarConfig(noise="none"))
    sim = Simulator(room, cfg, seed=0)
    out = sim.reset(np.array([1.0, 1.2, math.pi / 2]))  # facing +y; room [0, 4] × [0, 3]
    r = out.scan.ranges
    assert out.scan.angles.shape == r.shape == (360,)
    assert out.scan.angles[0] == 0.0 and out.scan.angles[90] == pytest.approx(math.pi / 2)
    assert r[0] == pytest.approx(3.0 - 1.2, abs=1e-9)   # ahead: north wall
    assert r[90] == pytest.approx(1.0, abs=1e-9)        # left: west wall
    assert r[180] == pytest.approx(1.2, abs=1e-9)       # behind: south wall
    assert r[270] == pytest.approx(3.0, abs=1e-9)       # right: east wall
    # end points are on the walls in the world frame
    pts = out.scan.points()
    c, s = math.cos(math.pi / 2), math.sin(math.pi / 2)
    world_pts = np.column_stack((1.0 + c * pts[:, 0] - s * pts[:, 1],
                                 1.2 + s * pts[:, 0] + c * pts[:, 1]))
    dist = np.min(np.abs(np.column_stack((world_pts[:, 0], 4 - world_pts[:, 0],
                                          world_pts[:, 1], 3 - world_pts[:, 1]))), axis=1)
    assert np.all(dist < room.resolution * 1.5)


def test_max_range_and_below_min(room) -> None:
    r = room.robot_radius
    far = LidarConfig(noise="none", range_max=1.0)
    out = Simulator(room, SimConfig(lidar=far), seed=0).reset(np.array([2.0, 1.5, 0.0]))
    assert np.all(np.isinf(out.scan.ranges))  # every wall is > 1 m away
    near = np.array([r + 0.005, 1.5, 0.0])  # the west wall 0.11 m behind, < range_min 0.12
    out = Simulator(room, SimConfig(lidar=LidarConfig(noise="none")), seed=0).reset(near)
    assert math.isnan(out.scan.ranges[180])
    cfg = SimConfig(lidar=LidarConfig(noise="none", below_min="-inf"))
    out = Simulator(room, cfg, seed=0).reset(near)
    assert out.scan.ranges[180] == -math.inf


def test_lds01_noise_has_the_documented_spread(room) -> None:
    pose = np.array([2.0, 1.5, 0.3])
    exact = Simulator(room, SimConfig(lidar=LidarConfig(noise="none")), seed=0).reset(pose)
    sim = Simulator(room, seed=1)
    z = []
    for k in range(20):
        out = sim.reset(pose, seed=k)
        z.append((out.scan.ranges - exact.scan.ranges) / (0.025 * exact.scan.ranges))
    z = np.concatenate(z)
    assert abs(z.mean()) < 0.05
    assert z.std() == pytest.approx(1.0, abs=0.05)


def test_bad_commands_and_poses_are_refused(room) -> None:
    sim = Simulator(room, seed=0)
    sim.reset()
    for v, w in ((math.nan, 0.0), (0.1, math.inf), (-math.inf, 0.0)):
        with pytest.raises(InvalidArgumentError, match="finite"):
            sim.step(v, w)
    with pytest.raises(InvalidArgumentError, match="inside an obstacle"):
        sim.reset(np.array([-0.05, 1.0, 0.0]))
    with pytest.raises(InvalidArgumentError, match="three finite numbers"):
        sim.reset(np.array([1.0, 1.0]))
    with pytest.raises(InvalidArgumentError, match="inside an obstacle"):
        sim.kidnap(np.array([0.05, 0.05, 0.0]))


def test_kidnap_teleports_without_odometry(room) -> None:
    cfg = SimConfig(robot=EXACT_ROBOT)
    sim = Simulator(room, cfg, seed=0)
    sim.reset(np.array([1.0, 1.0, 0.0]))
    sim.kidnap(np.array([3.0, 2.0, 1.0]))
    out = sim.step(0.2, 0.0)
    assert out.true_pose == pytest.approx([3.0 + 0.04 * math.cos(1.0),
                                           2.0 + 0.04 * math.sin(1.0), 1.0], abs=1e-12)
    assert out.odometry.delta == pytest.approx([0.04, 0.0, 0.0], abs=1e-12)


def test_frozen_lidar_repeats_the_scan(room) -> None:
    faults = LidarFaultConfig(freeze_probability=1.0, freeze_steps=3)
    sim = Simulator(room, SimConfig(lidar=LidarConfig(faults=faults)), seed=0)
    first = sim.reset(np.array([1.0, 1.0, 0.0]))
    outs = [sim.step(0.2, 0.0) for _ in range(4)]
    for out in outs[:3]:
        assert np.array_equal(out.scan.ranges, first.scan.ranges)
    assert not np.array_equal(outs[3].scan.ranges, first.scan.ranges)
    assert outs[2].scan.time == pytest.approx(0.6)


def test_sector_and_beam_dropouts(room) -> None:
    pose = np.array([2.0, 1.5, 0.0])  # every wall within 2.5 m: all beams return
    sector = LidarFaultConfig(sector_probability=1.0, sector_width=math.pi / 2)
    out = Simulator(room, SimConfig(lidar=LidarConfig(faults=sector)), seed=3).reset(pose)
    dead = np.isinf(out.scan.ranges)
    assert dead.sum() == 90
    assert np.count_nonzero(np.diff(np.r_[dead, dead[0]].astype(int)) != 0) == 2  # contiguous
    beams = LidarFaultConfig(beam_dropout=0.5)
    out = Simulator(room, SimConfig(lidar=LidarConfig(faults=beams)), seed=3).reset(pose)
    assert 130 < np.isinf(out.scan.ranges).sum() < 230


def test_wheel_slip_makes_odometry_over_report(room) -> None:
    slip = SlipConfig(probability=1.0, steps=100, factor=0.5)
    cfg = SimConfig(robot=EXACT_ROBOT.model_copy(update={"slip": slip}))
    sim = Simulator(room, cfg, seed=0)
    sim.reset(np.array([1.0, 1.5, 0.0]))
    reported = 0.0
    for _ in range(5):
        reported += sim.step(0.2, 0.0).odometry.delta[0]
    assert sim.pose[0] == pytest.approx(1.0 + 0.5 * 5 * 0.04, abs=1e-12)
    assert reported == pytest.approx(5 * 0.04, abs=1e-12)

"""Robot: unicycle kinematics vs closed form, collision stops, the odometry noise model."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pulslam.sims import Simulator
from pulslam.sims.config import LidarConfig, OdometryNoiseConfig, RobotConfig, SimConfig
from pulslam.sims.robot import arc_pose, odometry_sample
from pulslam.types import between, compose

EXACT = SimConfig(robot=RobotConfig(odometry=OdometryNoiseConfig(
    alpha1=0, alpha2=0, alpha3=0, alpha4=0)), lidar=LidarConfig(noise="none"))


def test_straight_line(room) -> None:
    sim = Simulator(room, EXACT, seed=0)
    sim.reset(np.array([1.0, 1.0, math.pi / 6]))
    for k in range(1, 11):
        out = sim.step(0.2, 0.0)
        d = 0.2 * 0.2 * k
        assert out.true_pose == pytest.approx(
            [1.0 + d * math.cos(math.pi / 6), 1.0 + d * math.sin(math.pi / 6), math.pi / 6],
            abs=1e-12)
        assert out.time == pytest.approx(0.2 * k)
        assert not out.collided


def test_full_circle_follows_the_closed_form(room) -> None:
    n, dt = 50, 0.2
    omega = 2 * math.pi / (n * dt)
    v = 0.1
    radius = v / omega
    x0, y0 = 2.0, 1.2
    sim = Simulator(room, EXACT, seed=0)
    sim.reset(np.array([x0, y0, 0.0]))
    cx, cy = x0, y0 + radius  # turning left around this centre
    for k in range(1, n + 1):
        out = sim.step(v, omega)
        a = omega * k * dt
        want = [cx + radius * math.sin(a), cy - radius * math.cos(a),
                math.pi - ((math.pi - a) % (2 * math.pi))]
        assert out.true_pose[:2] == pytest.approx(want[:2], abs=1e-9)
        assert math.cos(out.true_pose[2] - want[2]) == pytest.approx(1.0, abs=1e-12)
    assert sim.pose == pytest.approx([x0, y0, 0.0], abs=1e-9)


def test_arc_pose_matches_integration_of_small_steps() -> None:
    x, y, th = 0.3, -0.2, 0.7
    v, w, t = 0.22, -1.3, 0.8
    want = np.array([x, y, th])
    m = 20000
    for _ in range(m):  # midpoint rule, error O(1/m²)
        mid = want[2] + 0.5 * w * t / m
        want = want + np.array([v * math.cos(mid), v * math.sin(mid), w]) * (t / m)
    got = arc_pose(x, y, th, v, w, t)
    assert got[:2] == pytest.approx(want[:2], abs=1e-9)
    assert got[2] == pytest.approx(want[2], abs=1e-9)


def test_collision_stops_the_robot_at_the_wall(room) -> None:
    r = room.robot_radius
    sim = Simulator(room, EXACT, seed=0)
    sim.reset(np.array([3.0, 1.5, 0.0]))  # the east wall's face is x = 4
    hit = None
    for k in range(40):
        out = sim.step(0.22, 0.0)
        if out.collided:
            hit = k
            break
    assert hit is not None
    x = sim.pose[0]
    assert 4.0 - r - 1e-3 - 1e-9 <= x <= 4.0 - r
    assert sim.pose[1] == pytest.approx(1.5, abs=1e-12)
    # pushing on: stays put, still collided; the odometry reports (almost) no motion
    out = sim.step(0.22, 0.0)
    assert out.collided
    assert sim.pose[0] == pytest.approx(x, abs=1e-3)
    assert abs(out.odometry.delta[0]) < 1e-3
    # turning in place never collides for a disc, and it can drive away
    out = sim.step(0.0, 1.0)
    assert not out.collided
    sim.reset(np.array([x, 1.5, math.pi]))
    out = sim.step(0.2, 0.0)
    assert not out.collided
    assert sim.pose[0] == pytest.approx(x - 0.04, abs=1e-12)


def test_commands_are_clipped_to_the_robot_limits(room) -> None:
    sim = Simulator(room, EXACT, seed=0)
    sim.reset(np.array([1.0, 1.5, 0.0]))
    sim.step(5.0, 0.0)
    assert sim.pose[0] == pytest.approx(1.0 + 0.22 * 0.2)


def test_noise_free_odometry_is_the_true_motion(room) -> None:
    sim = Simulator(room, EXACT, seed=0)
    prev = sim.reset(np.array([1.0, 1.0, 0.3])).true_pose
    for v, w in ((0.2, 0.5), (-0.1, 0.0), (0.0, -1.0), (0.15, -0.3)):
        out = sim.step(v, w)
        want = between(prev, out.true_pose)
        assert out.odometry.delta == pytest.approx(want, abs=1e-12)
        assert np.allclose(out.odometry.covariance, np.eye(3) * 1e-10, atol=1e-15)
        prev = out.true_pose


def test_odometry_covariance_is_the_first_order_model() -> None:
    """Monte Carlo covariance of the sampled odometry equals the reported one (small noise)."""
    a = (2e-3, 1e-3, 2e-3, 1e-4)
    dx, dy, dth = 0.04, 0.004, 0.1
    rng = np.random.default_rng(0)
    n = 40_000
    normals = rng.standard_normal((n, 3))
    deltas = np.empty((n, 3))
    d = np.empty(3)
    cov = np.empty((3, 3))
    for k in range(n):
        odometry_sample(dx, dy, dth, *a, *normals[k], 0.0, d, cov)
        deltas[k] = d
    odometry_sample(dx, dy, dth, *a, 0.0, 0.0, 0.0, 0.0, d, cov)
    assert d == pytest.approx([dx, dy, dth], abs=1e-12)
    emp = np.cov(deltas.T)
    assert np.allclose(emp, cov, rtol=0.06, atol=0.03 * np.sqrt(np.outer(np.diag(cov),
                                                                        np.diag(cov))).max())
    assert deltas.mean(axis=0) == pytest.approx([dx, dy, dth], abs=3 * np.sqrt(np.diag(cov)
                                                                            / n).max())
    # the model by hand: rot1 = atan2(dy, dx), trans = |d|, rot2 = dth − rot1
    r1, t = math.atan2(dy, dx), math.hypot(dx, dy)
    r2 = dth - r1
    var_theta = (a[0] * r1**2 + a[1] * t**2) + (a[0] * r2**2 + a[1] * t**2)
    assert cov[2, 2] == pytest.approx(var_theta, rel=1e-12)


def test_backward_motion_has_no_half_turn_noise() -> None:
    d = np.empty(3)
    cov = np.empty((3, 3))
    odometry_sample(-0.04, 0.0, 0.0, 1e-2, 0.0, 1e-2, 0.0, 0.0, 0.0, 0.0, 0.0, d, cov)
    assert cov[2, 2] == pytest.approx(0.0, abs=1e-15)  # no α1·π² from "turning around"
    assert cov[0, 0] == pytest.approx(1e-2 * 0.04**2)


def test_dead_reckoning_drifts_tens_of_centimetres_over_2000_steps(builtin_worlds) -> None:
    """The default odometry noise: visible but realistic drift (seeded, so exact)."""
    sim = Simulator(builtin_worlds["env4"], seed=0)
    out = sim.reset()
    rng = np.random.default_rng(0)
    est = out.true_pose.copy()
    turning, omega = 0, 0.0
    errors = []
    for _ in range(2000):
        front = out.scan.ranges[np.r_[0:20, 340:360]]
        if turning == 0 and (out.collided or np.nanmin(np.nan_to_num(front, nan=0.0)) < 0.45):
            turning, omega = int(rng.integers(5, 20)), (0.4 if rng.random() < 0.5 else -0.4)
        v, w = (0.0, omega) if turning else (0.2, 0.0)
        turning = max(turning - 1, 0)
        out = sim.step(v, w)
        est = compose(est, out.odometry.delta)
        errors.append(math.hypot(est[0] - out.true_pose[0], est[1] - out.true_pose[1]))
    assert 0.1 < max(errors) < 1.0


def test_collision_with_a_cylinder_stops_at_contact() -> None:
    from pulslam.sims import make_world
    from pulslam.sims.shapes import paint_circle

    res, cx, cy, rad = 0.02, 2.0, 1.0, 0.3
    grid = np.zeros((100, 200), dtype=bool)
    paint_circle(grid, np.zeros(2), res, cx, cy, rad)
    world = make_world("cyl", grid, res, (0.0, 0.0), start_poses=[[0.8, 1.1, 0.0]])
    sim = Simulator(world, EXACT, seed=0)
    sim.reset()
    collided = False
    for _ in range(60):
        collided = sim.step(0.2, 0.0).collided or collided
        if collided:
            break
    assert collided
    gap = math.hypot(sim.pose[0] - cx, sim.pose[1] - cy) - rad - world.robot_radius
    # raster circle within res/√2 of the true one; stop within 1 mm of contact
    assert -res / math.sqrt(2) - 1e-9 <= gap <= res / math.sqrt(2) + 1e-3
    assert sim.pose[1] == pytest.approx(1.1, abs=1e-12)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_random_driving_never_ends_inside_an_obstacle(builtin_worlds, seed: int) -> None:
    world = builtin_worlds["lab"]
    sim = Simulator(world, seed=seed)
    sim.reset()
    rng = np.random.default_rng(seed)
    for _ in range(150):
        v, w = rng.uniform(-0.3, 0.3), rng.uniform(-3.0, 3.0)
        out = sim.step(v, w)
        assert world.is_free_pose(out.true_pose[0], out.true_pose[1])

"""Raycasting: the kernel against exact ray/box geometry and analytic walls and circles."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pulslam.sims import make_world
from pulslam.sims.raycast import cast_ray, cast_rays, clearance_field, footprint_blocked
from pulslam.sims.shapes import paint_circle


def brute_force_range(occ: np.ndarray, gx: float, gy: float, dx: float, dy: float) -> float:
    """Entry distance (cells) of the ray into the nearest occupied cell box (slab test)."""
    best = math.inf
    for row, col in zip(*np.nonzero(occ), strict=True):
        t0, t1 = -math.inf, math.inf
        for p, d, lo in ((gx, dx, col), (gy, dy, row)):
            if abs(d) < 1e-15:
                if not lo <= p < lo + 1:
                    t0, t1 = math.inf, -math.inf
                continue
            a, b = (lo - p) / d, (lo + 1 - p) / d
            t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
        if t0 <= t1 and t1 >= 0:
            best = min(best, max(t0, 0.0))
    return best


RANDOM_GRID = np.random.default_rng(3).random((40, 50)) < 0.04


@settings(max_examples=150, deadline=None)
@given(gx=st.floats(0.5, 49.5), gy=st.floats(0.5, 39.5), angle=st.floats(-math.pi, math.pi))
def test_kernel_equals_exact_cell_entry(gx: float, gy: float, angle: float) -> None:
    # generic positions: nudge off exact cell corners/edges, where touching a cell at a single
    # point or along its edge is a tie that either convention may break
    gx += 1e-7 * math.sqrt(2)
    gy += 1e-7 * math.sqrt(3)
    angle += 1e-9 * math.pi
    occ = RANDOM_GRID
    safe = clearance_field(occ)
    dx, dy = math.cos(angle), math.sin(angle)
    got = cast_ray(safe, gx, gy, dx, dy, 1e9)
    want = brute_force_range(occ, gx, gy, dx, dy)
    if math.isinf(want):
        assert math.isinf(got)
    else:
        assert abs(got - want) < 1e-9


def test_axis_aligned_and_diagonal_rays_by_hand() -> None:
    occ = np.zeros((10, 10), dtype=bool)
    occ[:, 7] = True  # a wall whose left face is at x = 7 cells
    occ[8, :] = True  # a wall whose bottom face is at y = 8 cells
    safe = clearance_field(occ)
    assert cast_ray(safe, 2.5, 3.5, 1.0, 0.0, 100.0) == 4.5
    assert cast_ray(safe, 2.5, 3.5, 0.0, 1.0, 100.0) == 4.5
    s = math.sqrt(0.5)
    # from (2, 3) at 45°: reaches x = 7 at t = 5√2, y = 8 at t = 5√2 — the corner
    assert abs(cast_ray(safe, 2.0, 3.0, s, s, 100.0) - 5 * math.sqrt(2)) < 1e-12
    assert math.isinf(cast_ray(safe, 2.5, 3.5, -1.0, 0.0, 100.0))  # leaves the raster
    assert math.isinf(cast_ray(safe, 2.5, 3.5, 1.0, 0.0, 4.0))  # beyond max range
    assert cast_ray(safe, 7.5, 3.5, 1.0, 0.0, 100.0) == 0.0  # starts inside a wall


@settings(max_examples=60, deadline=None)
@given(x=st.floats(0.3, 3.7), y=st.floats(0.3, 2.7), theta=st.floats(-math.pi, math.pi))
def test_ranges_match_analytic_walls(room, x: float, y: float, theta: float) -> None:
    """Room interior [0, 4] × [0, 3]: beams within 60° of a wall's normal hit it within a
    cell (half a cell across the wall ⇒ ≤ res/cos 60° along the beam)."""
    n = 360
    angles = np.arange(n) * 2 * math.pi / n
    out = np.empty(n)
    cast_rays(room.clearance, room.origin[0], room.origin[1], room.resolution, x, y, theta,
              np.cos(angles), np.sin(angles), 10.0, out)
    world_angles = theta + angles
    dx, dy = np.cos(world_angles), np.sin(world_angles)
    with np.errstate(divide="ignore", over="ignore"):
        tx = np.where(dx > 0, (4.0 - x) / dx, np.where(dx < 0, -x / dx, np.inf))
        ty = np.where(dy > 0, (3.0 - y) / dy, np.where(dy < 0, -y / dy, np.inf))
    want = np.minimum(tx, ty)
    cos_inc = np.where(tx < ty, np.abs(dx), np.abs(dy))
    ok = cos_inc > 0.5
    assert ok.sum() > 100
    assert np.max(np.abs(out[ok] - want[ok])) <= room.resolution + 1e-9
    # every beam: never passes through a wall, never short by more than a cell diagonal
    assert np.all(out <= want + 1e-9 + room.resolution / np.maximum(cos_inc, 1e-9))
    assert np.all(out >= want - math.sqrt(2) * room.resolution / np.maximum(cos_inc, 1e-3))


def test_ranges_match_analytic_circle() -> None:
    res, radius, cx, cy = 0.02, 0.5, 2.0, 2.0
    grid = np.zeros((200, 200), dtype=bool)
    origin = np.zeros(2)
    paint_circle(grid, origin, res, cx, cy, radius)
    world = make_world("circle", grid, res, origin, start_poses=[[0.5, 0.5, 0.0]])
    rng = np.random.default_rng(0)
    checked = 0
    for _ in range(200):
        x, y = rng.uniform(0.3, 3.7, size=2)
        if math.hypot(x - cx, y - cy) < radius + 0.2:
            continue
        # aim at the circle with impact parameter b ≤ 0.7 R (incidence ≤ 45°)
        b = rng.uniform(-0.7, 0.7) * radius
        d = math.hypot(cx - x, cy - y)
        heading = math.atan2(cy - y, cx - x) + math.asin(b / d)
        want = d * math.cos(math.asin(b / d)) - math.sqrt(radius**2 - b**2)
        out = np.empty(1)
        cast_rays(world.clearance, 0.0, 0.0, res, x, y, heading, np.ones(1), np.zeros(1),
                  10.0, out)
        # the raster circle differs from the true one by ≤ res/√2 radially
        assert abs(out[0] - want) <= res / math.sqrt(2) / math.cos(math.asin(0.7)) + 1e-9
        checked += 1
    assert checked > 100


def test_footprint_blocked_is_exact_disc_versus_cells() -> None:
    occ = np.zeros((20, 20), dtype=bool)
    occ[10, 10] = True  # the cell [1.0, 1.1) × [1.0, 1.1) at res 0.1
    safe = clearance_field(occ)
    r = 0.25
    # touching from the left: centre 0.25 left of x = 1.0
    assert not footprint_blocked(safe, 0.0, 0.0, 0.1, 1.0 - r - 1e-6, 1.05, r)
    assert footprint_blocked(safe, 0.0, 0.0, 0.1, 1.0 - r + 1e-6, 1.05, r)
    # diagonal: distance to the corner (1.1, 1.1)
    d = r / math.sqrt(2)
    assert not footprint_blocked(safe, 0.0, 0.0, 0.1, 1.1 + d + 1e-6, 1.1 + d + 1e-6, r)
    assert footprint_blocked(safe, 0.0, 0.0, 0.1, 1.1 + d - 1e-3, 1.1 + d - 1e-3, r)
    # off the raster counts as blocked
    assert footprint_blocked(safe, 0.0, 0.0, 0.1, 0.1, 1.0, r)


def test_clearance_is_a_safe_jump() -> None:
    """From any point of a free cell, a jump of its clearance never enters an occupied cell."""
    occ = RANDOM_GRID
    safe = clearance_field(occ)
    rng = np.random.default_rng(1)
    rows, cols = np.nonzero(occ)
    for _ in range(300):
        r, c = rng.integers(0, occ.shape[0]), rng.integers(0, occ.shape[1])
        if occ[r, c]:
            assert safe[r, c] < 0
            continue
        p = np.array([c, r]) + rng.random(2)
        # distance from p to every occupied box
        nx = np.clip(p[0], cols, cols + 1) - p[0]
        ny = np.clip(p[1], rows, rows + 1) - p[1]
        assert safe[r, c] <= np.min(np.hypot(nx, ny)) + 1e-6


def test_rays_along_cell_boundaries_terminate_and_hit() -> None:
    """Regression: a beam at 270° has |dx| ≈ 1.8e-16; from a point on a cell boundary it
    used to step back after a jump and walk forever."""
    occ = np.zeros((60, 60), dtype=bool)
    occ[5, :] = True  # a wall whose top face is at y = 6 cells
    safe = clearance_field(occ)
    for angle in (1.5 * math.pi, 0.5 * math.pi, math.pi, 0.0, 0.25 * math.pi):
        for gx in (30.0, 30.5, 31.0):
            got = cast_ray(safe, gx, 40.0, math.cos(angle), math.sin(angle), 1e9)
            if angle == 1.5 * math.pi:
                assert abs(got - 34.0) < 1e-9
            else:
                assert got >= 0.0  # returns at all (inf or a hit)
    out = np.empty(360)
    angles = np.arange(360) * 2 * math.pi / 360
    cast_rays(safe, 0.0, 0.0, 1.0, 30.0, 40.0, 0.0, np.cos(angles), np.sin(angles), 100.0, out)
    assert abs(out[270] - 34.0) < 1e-9


@settings(max_examples=40, deadline=None)
@given(x=st.floats(0.2, 15.0), y=st.floats(0.2, 9.6), theta=st.floats(-math.pi, math.pi),
       n=st.sampled_from([1, 7, 360, 361]))
def test_interleaved_beams_equal_one_by_one(builtin_worlds, x, y, theta, n) -> None:
    """The four-at-a-time walk gives the same ranges as casting each beam alone."""
    world = builtin_worlds["env4"]
    # generic positions (as above): x = 6.0, y = 1.3 puts the sensor on a cell edge, and a
    # beam along it (theta ≈ −3e-233) touches two rows at once — a tie either walk may break
    x += 1e-7 * math.sqrt(2) * world.resolution
    y += 1e-7 * math.sqrt(3) * world.resolution
    angles = np.arange(n) * 2 * math.pi / n
    out = np.empty(n)
    ox, oy, res = world.origin[0], world.origin[1], world.resolution
    cast_rays(world.clearance, ox, oy, res, x, y, theta, np.cos(angles), np.sin(angles),
              3.5, out)
    gx, gy = (x - ox) / res, (y - oy) / res
    for i, a in enumerate(angles):
        ct, st_ = math.cos(theta), math.sin(theta)
        dx = ct * math.cos(a) - st_ * math.sin(a)
        dy = st_ * math.cos(a) + ct * math.sin(a)
        t = cast_ray(world.clearance, gx, gy, dx, dy, 3.5 / res) * res
        want = t if t <= 3.5 else math.inf
        assert out[i] == want or abs(out[i] - want) < 1e-12  # FMA rounding of dx, dy

"""World geometry: free region, default start, coordinate conversions, start checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pulslam.errors import WorldError
from pulslam.sims import make_world
from pulslam.sims.shapes import paint_box, paint_circle, paint_polygon, paint_segment
from pulslam.sims.world import default_start


def test_free_area_of_an_empty_room_is_the_swept_rounded_rectangle(room) -> None:
    # the disc of radius r sweeps the room except the four corner gaps of area r² − πr²/4
    r = room.robot_radius
    want = 4.0 * 3.0 - (4.0 - math.pi) * r * r
    assert room.free_area == pytest.approx(want, abs=0.02)  # discretisation of a 0.02 m grid
    assert room.area_env == room.free_area
    assert room.free_area == room.free_mask.sum() * room.resolution**2


def test_unreachable_pockets_do_not_count(make_room) -> None:
    res = 0.02
    world = make_room(4.0, 3.0, res)
    grid = np.array(world.occupancy)
    origin = world.origin
    # a closed 1 m × 1 m box of walls in the room: its inside is free but unreachable
    for a, b in (((2.5, 0.5), (3.5, 0.5)), ((3.5, 0.5), (3.5, 1.5)), ((3.5, 1.5), (2.5, 1.5)),
                 ((2.5, 1.5), (2.5, 0.5))):
        paint_segment(grid, origin, res, a, b, 0.06)
    # a 0.1 m gap beside the west wall, narrower than the robot: free but not enterable
    paint_box(grid, origin, res, 0.15, 2.5, 0.1, 1.0)
    boxed = make_world("boxed", grid, res, origin, start_poses=[[1.0, 1.0, 0.0]])
    for x, y in ((3.0, 1.0), (0.05, 2.5)):
        row, col = boxed.world_to_cell(np.array([x, y]))
        assert not boxed.occupancy[row, col]
        assert not boxed.free_mask[row, col]
    # lost: the walled square with its inside (1.06²) and the slab plus its gap (0.2 × 1)
    lost = world.free_area - boxed.free_area
    assert lost == pytest.approx(1.06**2 + 0.2, abs=0.06)


def test_world_to_cell_and_back(room) -> None:
    xy = np.array([[0.0, 0.0], [1.234, 2.5], [3.99, 2.99]])
    rc = room.world_to_cell(xy)
    centres = room.cell_to_world(rc)
    assert np.all(np.abs(centres - xy) <= room.resolution / 2 + 1e-12)
    # cell (row, col) covers x ∈ [ox + col·res, …): check one by hand
    ox, oy = room.origin
    assert rc[1].tolist() == [math.floor((2.5 - oy) / 0.02), math.floor((1.234 - ox) / 0.02)]
    grid = room.cell_centers()
    assert grid.shape == (*room.shape, 2)
    assert grid[0, 0].tolist() == pytest.approx([ox + 0.01, oy + 0.01])
    xmin, xmax, ymin, ymax = room.extent
    assert (xmax - xmin, ymax - ymin) == pytest.approx(room.size)


def test_is_free_pose_uses_the_footprint(room) -> None:
    r = room.robot_radius
    assert room.is_free_pose(r + 0.005, 1.5)
    assert not room.is_free_pose(r - 0.005, 1.5)
    assert room.is_free_pose(0.05, 1.5, radius=0.04)
    assert not room.is_free_pose(float("nan"), 1.0)


def test_default_start_is_deepest_free_cell() -> None:
    res = 0.05
    grid = np.zeros((60, 100), dtype=bool)  # 5 m × 3 m
    grid[0, :] = grid[-1, :] = grid[:, 0] = grid[:, -1] = True
    start = default_start(grid, res, np.zeros(2))
    # the centre of the room, up to a cell: the free cells span x ∈ [0.05, 4.95]
    assert start[0] == pytest.approx(2.5, abs=res)
    assert start[1] == pytest.approx(1.5, abs=res)
    assert start[2] == 0.0
    # a second, larger room wins
    big = np.ones((60, 200), dtype=bool)
    big[5:20, 5:40] = False  # small
    big[5:55, 60:195] = False  # large
    s2 = default_start(big, res, np.zeros(2))
    assert 3.0 < s2[0] < 9.75


def test_start_inside_an_obstacle_is_refused() -> None:
    grid = np.zeros((50, 50), dtype=bool)
    paint_circle(grid, np.zeros(2), 0.02, 0.5, 0.5, 0.2)
    with pytest.raises(WorldError, match="inside an obstacle"):
        make_world("w", grid, 0.02, (0.0, 0.0), start_poses=[[0.5, 0.5, 0.0]])
    with pytest.raises(WorldError, match="resolution"):
        make_world("w", grid, -0.02, (0.0, 0.0))
    with pytest.raises(WorldError, match="origin"):
        make_world("w", grid, 0.02, (0.0, float("nan")))


def test_shapes_rasterise_by_cell_centre() -> None:
    res = 0.1
    grid = np.zeros((20, 20), dtype=bool)
    paint_box(grid, np.zeros(2), res, 1.0, 1.0, 0.4, 0.2)  # x [0.8, 1.2], y [0.9, 1.1]
    rows, cols = np.nonzero(grid)
    assert (rows.min(), rows.max(), cols.min(), cols.max()) == (9, 10, 8, 11)
    tri = np.zeros((20, 20), dtype=bool)
    paint_polygon(tri, np.zeros(2), res, np.array([[0.0, 0.0], [2.05, 0.0], [0.0, 2.05]]))
    # cells whose centre ((c + 0.5)·res, (r + 0.5)·res) lies below the line x + y = 2.05
    rr, cc = np.mgrid[0:20, 0:20]
    assert np.array_equal(tri, (cc + rr + 1) * res < 2.05)


def test_shapes_painted_in_row_chunks_equal_one_pass(monkeypatch) -> None:
    import pulslam.sims.shapes as shapes

    def paint_all() -> np.ndarray:
        g = np.zeros((300, 200), dtype=bool)
        shapes.paint_box(g, np.zeros(2), 0.05, 5.0, 7.0, 1e6, 2.0, 0.3)  # clipped to raster
        shapes.paint_circle(g, np.zeros(2), 0.05, 3.0, 3.0, 2.0)
        shapes.paint_polygon(g, np.zeros(2), 0.05, np.array([[6, 1], [9.5, 2], [7, 12]]))
        return g

    whole = paint_all()
    monkeypatch.setattr(shapes, "_CHUNK_CELLS", 150)  # < one row: one row per chunk
    assert np.array_equal(paint_all(), whole)
    assert 0.2 < whole.mean() < 0.8


def test_random_free_pose_keeps_clearance_and_is_seeded() -> None:
    from pulslam.errors import InvalidArgumentError
    from pulslam.sims.world import random_free_pose

    occ = np.zeros((40, 40), dtype=bool)  # 2 m × 2 m at 5 cm, one-cell walls
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    world = make_world("box", occ, 0.05, (0.0, 0.0), start_poses=[[1.0, 1.0, 0.0]])
    poses = [random_free_pose(world, 0.4, np.random.default_rng(s)) for s in range(50)]
    for x, y, theta in poses:
        # inner faces at 0.05 and 1.95 m: 0.4 m clearance leaves centres in [0.45, 1.55]
        assert 0.45 - 1e-9 <= x <= 1.55 + 1e-9 and 0.45 - 1e-9 <= y <= 1.55 + 1e-9
        assert -np.pi <= theta < np.pi
    assert len({(round(p[0], 3), round(p[1], 3)) for p in poses}) > 20
    again = random_free_pose(world, 0.4, np.random.default_rng(3))
    np.testing.assert_array_equal(again, poses[3])
    with pytest.raises(InvalidArgumentError, match="random_start_clearance"):
        random_free_pose(world, 1.2, np.random.default_rng(0))
    with pytest.raises(InvalidArgumentError, match="clearance"):
        random_free_pose(world, 0.0, np.random.default_rng(0))

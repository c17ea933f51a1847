"""The generated city world, its route and the route driver of the SLAM scaling benchmark."""

from __future__ import annotations

import numpy as np
import pytest

from pulslam.sims import Simulator
from pulslam.sims.drive import RouteDriver, city_lines, city_route, city_world


def test_city_lines_are_seeded_and_irregular() -> None:
    lines = city_lines(4, (6.0, 10.0), 2.0, seed=1)
    assert lines[0] == 0.0 and len(lines) == 5
    gaps = np.diff(lines)
    assert np.all((gaps >= 6.0) & (gaps <= 10.0)) and np.ptp(gaps) > 0.1
    np.testing.assert_array_equal(lines, city_lines(4, (6.0, 10.0), 2.0, seed=1))
    with pytest.raises(ValueError, match="street < pitch"):
        city_lines(4, (1.5, 3.0), 2.0)


def test_city_world_has_streets_between_square_blocks() -> None:
    world = city_world(2, (6.0, 6.0), 2.0, resolution=0.1)
    assert world.shape == (140, 140)  # 2 streets + blocks every 6 m, + a last 2 m street = 14 m
    occ = world.occupancy

    def at(x: float, y: float) -> bool:
        return bool(occ[int(y / 0.1), int(x / 0.1)])

    assert at(4.0, 4.0) and at(10.0, 10.0)  # inside the two blocks of the first row/column
    assert not at(1.0, 4.0) and not at(7.0, 7.0) and not at(13.0, 10.0)  # streets, crossing
    assert at(0.05, 5.0) and at(13.95, 5.0)  # boundary walls
    # 14² m² minus four 4 m blocks minus the 0.2 m boundary wall (≈ 11 m²).
    assert world.free_area == pytest.approx(196 - 4 * 16 - 4 * 0.2 * 13.8, abs=0.5)


def test_route_visits_every_street_both_ways() -> None:
    route = city_route(2, (6.0, 6.0), 2.0)
    centres = [1.0, 7.0, 13.0]
    # Pass 1: east–west streets, serpentine; pass 2: north–south, back from where it ended.
    assert route[:6].tolist() == [[1, 1], [13, 1], [13, 7], [1, 7], [1, 13], [13, 13]]
    assert route[6:].tolist() == [[13, 13], [13, 1], [7, 1], [7, 13], [1, 13], [1, 1]]
    assert set(route[:, 0]) == set(centres) == set(route[:, 1])


def test_route_driver_drives_the_city_without_touching_a_wall() -> None:
    world = city_world(2, (6.0, 6.0), 2.0, resolution=0.05)
    sim = Simulator(world, seed=0)
    st = sim.reset()
    driver = RouteDriver(city_route(2, (6.0, 6.0), 2.0))
    steps = 0
    while not driver.done and steps < 6000:
        st = sim.step(*driver.command(st.true_pose))
        assert not st.collided
        steps += 1
    assert driver.done
    np.testing.assert_allclose(st.true_pose[:2], [1.0, 1.0], atol=0.15)
    assert driver.command(st.true_pose) == (0.0, 0.0)


def test_blocks_route_circles_each_block_in_serpentine_rows() -> None:
    route = city_route(2, (6.0, 6.0), 2.0, order="blocks").tolist()
    loop = [[1, 1], [7, 1], [7, 7], [1, 7], [1, 1]]  # block (0, 0), counter-clockwise
    assert route[:5] == loop
    assert route[5:11] == [[7, 1], [7, 1], [13, 1], [13, 7], [7, 7], [7, 1]]  # block (1, 0)
    # The second row starts above the last block of the first, then goes west.
    assert route[11:17] == [[7, 1], [7, 7], [13, 7], [13, 13], [7, 13], [7, 7]]
    assert route[-5:] == [[1, 7], [7, 7], [7, 13], [1, 13], [1, 7]]
    steps = np.abs(np.diff(np.array(route), axis=0))
    assert np.all((steps[:, 0] == 0) | (steps[:, 1] == 0))  # along streets only
    with pytest.raises(ValueError, match="order"):
        city_route(2, order="spiral")


def test_pillars_stand_against_block_faces_and_leave_streets_and_crossings_open() -> None:
    bare = city_world(2, (6.0, 6.0), 2.0, resolution=0.05)
    world = city_world(2, (6.0, 6.0), 2.0, resolution=0.05, pillar_spacing=1.0)
    added = world.occupancy & ~bare.occupancy
    assert added.sum() > 0
    rows, cols = np.nonzero(added)
    x, y = (cols + 0.5) * 0.05, (rows + 0.5) * 0.05
    # Every pillar cell lies within 0.3 m of a street face (street edges at 0, 6, 12 m and
    # 2, 8, 14 m) in one coordinate …
    faces = np.array([0.0, 2.0, 6.0, 8.0, 12.0, 14.0])
    near_x = np.min(np.abs(x[:, None] - faces[None, :]), axis=1) <= 0.3
    near_y = np.min(np.abs(y[:, None] - faces[None, :]), axis=1) <= 0.3
    assert np.all(near_x | near_y)
    # … and none is in a crossing (both coordinates inside a street).
    assert not np.any(((x % 6.0) < 2.0) & ((y % 6.0) < 2.0))
    # The route still drives without touching anything.
    sim = Simulator(world, seed=0)
    st = sim.reset()
    driver = RouteDriver(city_route(2, (6.0, 6.0), 2.0))
    while not driver.done:
        st = sim.step(*driver.command(st.true_pose))
        assert not st.collided
    with pytest.raises(ValueError, match="pillar"):
        city_world(2, pillar_spacing=1.0, pillar_size=1.0)

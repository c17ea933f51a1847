"""Shared fixtures of the simulator tests: built-in worlds loaded once per session."""

from __future__ import annotations

import numpy as np
import pytest

from pulslam.sims import World, load_world, make_world
from pulslam.sims.shapes import paint_box


@pytest.fixture(scope="session")
def builtin_worlds() -> dict[str, World]:
    """Every built-in world, loaded once (loading computes distance fields)."""
    from pulslam.sims import list_worlds

    return {name: load_world(name) for name in list_worlds()}


def box_room(width: float = 4.0, height: float = 3.0, res: float = 0.02,
             wall: float = 0.1) -> World:
    """An empty rectangular room: interior [0, width] × [0, height], walls outside it."""
    pad = wall + res
    origin = np.array([-pad, -pad])
    w = round((width + 2 * pad) / res)
    h = round((height + 2 * pad) / res)
    grid = np.zeros((h, w), dtype=bool)
    paint_box(grid, origin, res, width / 2, -wall / 2, width + 2 * wall, wall)
    paint_box(grid, origin, res, width / 2, height + wall / 2, width + 2 * wall, wall)
    paint_box(grid, origin, res, -wall / 2, height / 2, wall, height + 2 * wall)
    paint_box(grid, origin, res, width + wall / 2, height / 2, wall, height + 2 * wall)
    return make_world("room", grid, res, origin, start_poses=[[width / 2, height / 2, 0.0]])


@pytest.fixture(scope="session")
def room() -> World:
    """A 4 m × 3 m empty room at 0.02 m."""
    return box_room()


@pytest.fixture(scope="session")
def make_room():
    """The :func:`box_room` factory, for tests that need other sizes."""
    return box_room

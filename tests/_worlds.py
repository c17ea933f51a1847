"""Small hand-made worlds shared by the environment and run tests (5 cm cells)."""

from __future__ import annotations

import numpy as np

from pulslam.sims import World, make_world


def box_world(size_cells: int = 30, start: tuple[float, float, float] = (0.75, 0.75, 0.0)) -> World:
    """A square room of ``size_cells`` × 5 cm with one-cell walls (30 cells: inner faces at
    0.05 and 1.45 m)."""
    occ = np.zeros((size_cells, size_cells), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    return make_world("box", occ, 0.05, (0.0, 0.0), start_poses=[list(start)])


def two_rooms() -> World:
    """4 m × 2 m, split by a wall at x = 2 m with a door at y ∈ [0.8, 1.2] m."""
    occ = np.zeros((40, 80), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    occ[:, 40] = True
    occ[16:24, 40] = False
    return make_world("two_rooms", occ, 0.05, (0.0, 0.0), start_poses=[[0.5, 1.0, 0.0]])

"""``example-box[:SIZE]``: an empty square room of SIZE metres (default 5) with one pillar.

A world loader takes the name as the user wrote it and ``robot_radius=`` and returns a
:class:`pulslam.sims.world.World`; the part after ``:`` parameterises the family.
"""

from __future__ import annotations

import numpy as np

from pulslam.errors import WorldError
from pulslam.sims.world import World, make_world

RESOLUTION = 0.05


def load_box(name: str, robot_radius: float = 0.105) -> World:
    """The box world named ``example-box`` or ``example-box:SIZE`` (SIZE in metres, 3–20)."""
    _, _, arg = name.partition(":")
    try:
        size = float(arg) if arg else 5.0
    except ValueError:
        raise WorldError(f"world {name!r}: SIZE must be a number of metres, got {arg!r}") from None
    if not 3.0 <= size <= 20.0:
        raise WorldError(f"world {name!r}: SIZE must be in [3, 20] m, got {size}")
    n = round(size / RESOLUTION)
    blocked = np.zeros((n, n), dtype=bool)
    wall = 2  # cells
    blocked[:wall, :] = blocked[-wall:, :] = blocked[:, :wall] = blocked[:, -wall:] = True
    rr, cc = np.mgrid[0:n, 0:n]
    centre = (n * 0.6, n * 0.6)
    blocked |= (rr - centre[0]) ** 2 + (cc - centre[1]) ** 2 <= (0.25 / RESOLUTION) ** 2
    return make_world(name, blocked, RESOLUTION, (0.0, 0.0),
                      description=f"{size:g} m box with one pillar (example plugin)",
                      start_poses=[[1.0, 1.0, 0.0]], robot_radius=robot_radius,
                      source="pulslam_example_plugin")

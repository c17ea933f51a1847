"""Moved to :mod:`pulslam.sims.drive` (scripted drives are simulator tools, not SLAM).

Kept so that ``from pulslam.slam.drive import …`` keeps working.
"""

from __future__ import annotations

from pulslam.sims.drive import (
    ReactiveDriver,
    RouteDriver,
    city_lines,
    city_route,
    city_world,
    scripted_drive,
)

__all__ = ["ReactiveDriver", "RouteDriver", "city_lines", "city_route", "city_world",
           "scripted_drive"]

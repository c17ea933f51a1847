"""Small real worlds for fast exploration episodes (written as world YAML files)."""

from __future__ import annotations

from pathlib import Path

import pytest

TWO_ROOMS = """
name: two_rooms
description: two 3 m x 2.5 m rooms joined by a 0.9 m door
resolution: 0.02
bounds: {xmin: 0.0, ymin: 0.0, xmax: 6.0, ymax: 2.5, wall_thickness: 0.1}
walls:
  - {points: [[3.0, 0.0], [3.0, 0.8]], thickness: 0.1}
  - {points: [[3.0, 1.7], [3.0, 2.5]], thickness: 0.1}
circles:
  - {center: [1.5, 1.6], radius: 0.15}
starts:
  - [0.8, 0.8, 0.0]
t_max: 200.0
"""

NARROW_GAP = """
name: narrow_gap
description: a 4 m x 2.5 m room; a second room behind a 0.28 m gap the robot cannot plan through
resolution: 0.02
bounds: {xmin: 0.0, ymin: 0.0, xmax: 6.0, ymax: 2.5, wall_thickness: 0.1}
walls:
  - {points: [[4.0, 0.0], [4.0, 1.11]], thickness: 0.1}
  - {points: [[4.0, 1.39], [4.0, 2.5]], thickness: 0.1}
starts:
  - [3.0, 1.25, 0.0]
t_max: 200.0
"""


def _write(tmp_path_factory: pytest.TempPathFactory, name: str, text: str) -> Path:
    path = tmp_path_factory.mktemp("worlds") / f"{name}.yaml"
    path.write_text(text)
    return path


@pytest.fixture(scope="session")
def two_rooms_world(tmp_path_factory: pytest.TempPathFactory) -> str:
    """Path of the two-room world file."""
    return str(_write(tmp_path_factory, "two_rooms", TWO_ROOMS))


@pytest.fixture(scope="session")
def narrow_gap_world(tmp_path_factory: pytest.TempPathFactory) -> str:
    """Path of the narrow-gap world file."""
    return str(_write(tmp_path_factory, "narrow_gap", NARROW_GAP))

"""Built-in worlds: free areas as documented, valid starts, the paper's specification."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from pulslam.sims import list_worlds
from pulslam.sims.formats import builtin_world_path
from pulslam.yamlio import load_yaml_file

DOCS = Path(__file__).resolve().parents[2] / "docs" / "worlds.md"


def documented_free_areas() -> dict[str, float]:
    """The ``| name | free area m² | …`` rows of docs/worlds.md's built-in table."""
    rows = re.findall(r"^\| (\w+) \| ([0-9.]+) \|", DOCS.read_text(encoding="utf-8"), re.M)
    return {name: float(area) for name, area in rows}


def test_every_builtin_world_is_documented() -> None:
    assert sorted(documented_free_areas()) == list_worlds()


@pytest.mark.parametrize("name", ["env1", "env2", "env3", "env4", "lab", "tb3_house"])
def test_free_area_matches_the_documentation(builtin_worlds, name: str) -> None:
    world = builtin_worlds[name]
    assert world.free_area == pytest.approx(documented_free_areas()[name], rel=0.02)
    assert world.area_env == world.free_area
    assert world.t_max > 0
    for x, y, _theta in world.start_poses:
        assert world.is_free_pose(x, y)
        row, col = world.world_to_cell(np.array([x, y]))
        assert world.free_mask[row, col]


def test_test_worlds_span_the_papers_56_to_128_m2(builtin_worlds) -> None:
    areas = [builtin_worlds[n].free_area for n in ("env2", "env3", "env4")]
    assert areas[0] == pytest.approx(56.0, rel=0.02)
    assert areas[2] == pytest.approx(128.0, rel=0.02)
    assert areas[0] < areas[1] < areas[2]
    assert builtin_worlds["lab"].free_area == pytest.approx(60.0, rel=0.02)
    assert builtin_worlds["tb3_house"].free_area == pytest.approx(94.0, rel=0.02)


def test_env1_is_the_papers_training_room(builtin_worlds) -> None:
    world = builtin_worlds["env1"]
    spec = load_yaml_file(builtin_world_path("env1"))
    b = spec["bounds"]
    assert (b["xmax"] - b["xmin"], b["ymax"] - b["ymin"]) == (15.0, 3.0)
    xs = np.array([c["center"][0] for c in spec["circles"]])
    counts = np.histogram(xs, bins=[0, 3, 6, 9, 12, 15])[0]
    assert counts[0] == 0 and np.all(np.diff(counts) > 0)  # density grows left to right
    assert world.start_poses[0, 0] < 2.0  # starts on the left
    # every cylinder is on the raster with its radius
    for c in spec["circles"]:
        cx, cy, r = c["center"][0], c["center"][1], c["radius"]
        inside = world.world_to_cell(np.array([[cx, cy], [cx + r - 0.02, cy]]))
        outside = world.world_to_cell(np.array([cx - r - 0.02, cy]))
        assert world.occupancy[inside[:, 0], inside[:, 1]].all()
        assert not world.occupancy[outside[0], outside[1]]  # (west side: none touch a wall)


def test_tb3_house_is_the_shipped_ros_map(builtin_worlds) -> None:
    world = builtin_worlds["tb3_house"]
    assert world.resolution == 0.05
    assert world.origin.tolist() == [-10.0, -10.0]
    assert world.shape == (384, 384)
    pgm = builtin_world_path("tb3_house").parent / "turtlebot3_house.pgm"
    assert pgm.stat().st_size == 147508  # byte for byte the attributed file

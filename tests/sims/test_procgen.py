"""Procedural worlds: guarantees (doors, reachability, area, starts), determinism, errors."""

from __future__ import annotations

import hashlib
import itertools
import math
import subprocess
import sys
from functools import cache

import numpy as np
import pytest
from scipy import ndimage

from pulslam.errors import InvalidArgumentError, UnknownNameError
from pulslam.sims import load_world
from pulslam.sims.procgen import FAMILIES, SPLITS, Generated, build, generate
from pulslam.sims.world import configuration_space, make_world

SEEDS = (0, 1, 2, 3, 4, 5, 6, 7, 1_000_000, 1_000_001, 1_000_019, 1_000_020, 999_999)
"""Train, test and validation seeds checked for every family."""


@cache
def made(family: str, seed: int) -> Generated:
    return build(family, seed)


def digest(occupancy: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(occupancy).tobytes()).hexdigest()


def test_families_and_splits_do_not_overlap() -> None:
    assert FAMILIES == ("rooms", "corridors", "clutter", "house")
    spans = sorted((r.start, r.stop) for r in SPLITS.values())
    assert all(a[1] <= b[0] for a, b in itertools.pairwise(spans))
    assert len(SPLITS["test"]) == 20 and len(SPLITS["validation"]) == 20
    assert SPLITS["train"] == range(0, 1_000_000)


@pytest.mark.parametrize("family", FAMILIES)
@pytest.mark.parametrize("seed", SEEDS)
def test_guarantees(family: str, seed: int) -> None:
    g = made(family, seed)
    w = g.world
    assert w.name == f"generated:{family}/{seed}"
    assert 40.0 <= w.free_area <= 200.0
    assert w.resolution == 0.05 and w.robot_radius == 0.105
    # reachable share, recomputed from the raster: cells any footprint pose could sweep
    cspace = configuration_space(w.occupancy, w.resolution, w.robot_radius)
    sweepable = (ndimage.distance_transform_edt(~cspace) * w.resolution <= w.robot_radius) \
        & ~w.occupancy
    assert w.free_mask.sum() >= 0.95 * sweepable.sum()
    assert not (w.free_mask & ~sweepable).any()
    # starts: free, ≥ 0.3 m (default 0.4 m) from every blocked cell, in the reachable region
    depth = (ndimage.distance_transform_edt(~w.occupancy) - 0.5) * w.resolution
    for x, y, theta in w.start_poses:
        row, col = w.world_to_cell(np.array([x, y]))
        assert w.free_mask[row, col] and depth[row, col] >= 0.4 - 1e-9
        assert w.is_free_pose(x, y, radius=0.3)
        assert -math.pi < theta <= math.pi
    # LSD's constants as make_world's defaults give them
    assert w.t_max == pytest.approx(max(3.0 * w.free_area, 1.0))
    assert w.area_env == w.free_area


def _door_passable(g: Generated) -> None:
    w = g.world
    lo = 0.7 if g.family == "house" else 0.8
    for door in g.doors:
        assert door.width >= lo - 1e-9, door
        cx, cy = door.center
        reach = door.depth / 2 + 0.25
        # drive straight through: every pose along the passage keeps the disc clear
        for s in np.linspace(-reach, reach, 15):
            x, y = (cx + s, cy) if door.axis == 1 else (cx, cy + s)
            assert w.is_free_pose(x, y), (door, s)
            row, col = w.world_to_cell(np.array([x, y]))
            assert w.free_mask[row, col]


@pytest.mark.parametrize("family", FAMILIES)
def test_every_door_is_passable_by_the_footprint(family: str) -> None:
    doors = 0
    for seed in SEEDS:
        g = made(family, seed)
        _door_passable(g)
        doors += len(g.doors)
    if family != "clutter":
        assert doors > len(SEEDS)  # the family does have doors to check


def test_door_width_parameter_is_respected() -> None:
    for seed in range(4):
        g = build("rooms", seed, door_width=1.2)
        assert g.doors and all(1.2 <= d.width <= 1.25 for d in g.doors)
        _door_passable(g)


def test_area_and_room_parameters_are_respected() -> None:
    for seed in range(4):
        g = build("house", seed, area=(60, 90), rooms=(4, 4))
        assert 60 <= g.world.free_area <= 90
        assert g.rooms == 4
        g = build("rooms", seed, rooms=(7, 9), area=(120, 160))
        assert 7 <= g.rooms <= 9 and 120 <= g.world.free_area <= 160
        assert "parameters" in g.world.description


def _pockets(w) -> list[float]:  # type: ignore[no-untyped-def]
    """Areas (m²) of the free pockets of more than 2 m² outside the world's free space."""
    lab, _ = ndimage.label(~w.occupancy & ~w.free_mask)
    sizes = np.bincount(lab.ravel())[1:] * w.resolution ** 2
    return [float(a) for a in sizes if a > 2.0]


@pytest.mark.parametrize("family", ["rooms", "house"])
@pytest.mark.parametrize("count", [0, 1, 2])
def test_sealed_rooms_are_left_out_of_reach_and_of_the_free_space(family: str,
                                                                  count: int) -> None:
    side = 2.4 if family == "rooms" else 2.8
    for seed in range(3):
        g = build(family, seed, sealed_rooms=count)
        w = g.world
        assert g.sealed_rooms == count and g.rooms > count
        # each sealed room is a pocket of free floor (at least a room's) the start cannot
        # reach, walled off from the rest; by default there is none
        pockets = _pockets(w)
        assert len(pockets) == count and all(a > 0.6 * side * side for a in pockets)
        # reachability is measured on the rest: ≥ 95 % of what lies outside the pockets
        lab, _ = ndimage.label(~w.occupancy & ~w.free_mask)
        big = np.isin(lab, [i + 1 for i, a in enumerate(np.bincount(lab.ravel())[1:])
                            if a * w.resolution ** 2 > 2.0])
        cspace = configuration_space(w.occupancy, w.resolution, w.robot_radius) & ~big
        sweepable = (ndimage.distance_transform_edt(~cspace) * w.resolution
                     <= w.robot_radius) & ~w.occupancy
        assert w.free_mask.sum() >= 0.95 * sweepable.sum() and g.reachable >= 0.95
        # the free area (what completeness is measured on) is the reachable part, in range
        assert 40.0 <= w.free_area <= 200.0
        assert w.free_area == pytest.approx(w.free_mask.sum() * w.resolution ** 2)
        for x, y, _ in w.start_poses:
            assert w.free_mask[tuple(w.world_to_cell(np.array([x, y])))]
    if count == 0:  # the default: the same worlds as without the parameter
        assert digest(build(family, 1, sealed_rooms=0).world.occupancy) == digest(
            made(family, 1).world.occupancy)


def test_clutter_density_grows_the_obstacle_count() -> None:
    sparse = build("clutter", 3, density=0.05, area=(100, 100.0 + 60))
    dense = build("clutter", 3, density=0.6, area=(100, 100.0 + 60))
    n_sparse = ndimage.label(sparse.world.occupancy)[1]
    n_dense = ndimage.label(dense.world.occupancy)[1]
    assert n_dense > 3 * n_sparse


def test_assembled_world_equals_make_world() -> None:
    for family in FAMILIES:
        w = made(family, 1).world
        ref = make_world(w.name, w.occupancy, w.resolution, w.origin, description=w.description,
                         start_poses=w.start_poses)
        for field in ("occupancy", "free_mask", "clearance", "start_poses", "origin"):
            assert np.array_equal(getattr(ref, field), getattr(w, field)), field
        assert (ref.free_area, ref.t_max, ref.area_env) == (w.free_area, w.t_max, w.area_env)


def test_same_seed_same_world_other_seed_other_world() -> None:
    for family in FAMILIES:
        a, b = generate(family, 5), generate(family, 5)
        assert np.array_equal(a.occupancy, b.occupancy)
        assert np.array_equal(a.start_poses, b.start_poses)
        assert digest(a.occupancy) != digest(generate(family, 6).occupancy)
    # the same seed names a different world in each family
    assert len({digest(generate(f, 5).occupancy) for f in FAMILIES}) == 4


def test_determinism_across_processes() -> None:
    code = ("import hashlib, numpy as np\n"
            "from pulslam.sims.procgen import generate\n"
            "for f, s in [('rooms', 17), ('corridors', 3), ('clutter', 1000004), "
            "('house', 1000039)]:\n"
            "    w = generate(f, s)\n"
            "    print(hashlib.sha256(np.ascontiguousarray(w.occupancy).tobytes()).hexdigest(),"
            " repr(w.start_poses.tolist()))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env={"PYTHONHASHSEED": "12345", "PATH": "",
                                          "PYTHONPATH": ":".join(sys.path)}).stdout
    lines = out.strip().splitlines()
    for line, (f, s) in zip(lines, [("rooms", 17), ("corridors", 3), ("clutter", 1000004),
                                    ("house", 1000039)], strict=True):
        w = generate(f, s)
        assert line == f"{digest(w.occupancy)} {w.start_poses.tolist()!r}"


def test_load_world_of_a_generated_name() -> None:
    w = load_world("generated:house/17")
    assert np.array_equal(w.occupancy, generate("house", 17).occupancy)
    assert load_world("generated:rooms:test/1000003").name == "generated:rooms/1000003"
    with pytest.raises(InvalidArgumentError, match=r"distribution.*world_source"):
        load_world("generated:rooms")


@pytest.mark.parametrize("call, error, needle", [
    (lambda: generate("castle", 1), UnknownNameError, "unknown world family 'castle'"),
    (lambda: generate("rooms", -1), InvalidArgumentError, "outside every split"),
    (lambda: generate("rooms", 1_000_040), InvalidArgumentError, "test 1000000–1000019"),
    (lambda: generate("rooms", True), InvalidArgumentError, "whole number"),
    (lambda: generate("rooms", 1, area=(200, 40)), InvalidArgumentError,
     "area=.*inverted range"),
    (lambda: generate("rooms", 1, area=(1, 5)), InvalidArgumentError, r"area=.*\[10, 2000\]"),
    (lambda: generate("rooms", 1, rooms=40, area=30), InvalidArgumentError,
     "rooms=40.*need 230 m².*30 m²"),
    (lambda: generate("house", 1, door_width=0.25), InvalidArgumentError,
     "door_width=0.25.*at least 0.31 m"),
    (lambda: generate("corridors", 1, corridor_width=0.5), InvalidArgumentError,
     "corridor_width"),
    (lambda: generate("clutter", 1, density=(1, 0.5)), InvalidArgumentError, "density"),
    (lambda: generate("clutter", 1, shape="O"), InvalidArgumentError, "shape='O'"),
    (lambda: generate("rooms", 1, colour="red"), InvalidArgumentError,
     "unknown parameter 'colour'.*valid: area"),
    (lambda: generate("rooms", 1, join=1.5), InvalidArgumentError, r"join=1.5.*\[0, 1\]"),
    (lambda: generate("rooms", 1, resolution=0.5), InvalidArgumentError, "resolution"),
    (lambda: generate("rooms", 1, sealed_rooms=-1), InvalidArgumentError,
     r"sealed_rooms=-1.*\[0, 10000\]"),
    (lambda: generate("house", 1, sealed_rooms=(1, 2)), InvalidArgumentError,
     "sealed_rooms=.*one whole number"),
    (lambda: generate("house", 1, rooms=(3, 5), sealed_rooms=3), InvalidArgumentError,
     "sealed_rooms=3: must be fewer than the smallest room count 3"),
    (lambda: generate("clutter", 1, sealed_rooms=1), InvalidArgumentError,
     "unknown parameter 'sealed_rooms' for family 'clutter'"),
])
def test_bad_input_names_the_parameter(call, error, needle) -> None:
    with pytest.raises(error, match=needle) as info:
        call()
    assert "\n" not in str(info.value)


@pytest.mark.slow
@pytest.mark.parametrize("family", FAMILIES)
def test_frontier_maps_a_small_generated_world(family: str) -> None:
    """The worlds are explorable: frontier (oracle poses) maps ≥ 95 % of a small one."""
    from pulslam.config import load_config
    from pulslam.evaluate import make_method_explorer
    from pulslam.explore.runner import run_episode
    from pulslam.run import ExplorationRun

    world = generate(family, 11, area=(40, 60))
    config = load_config(None, ())
    run = ExplorationRun(world, "oracle", config, seed=0)
    run.reset(seed=0, start=world.start_poses[0].copy())
    result = run_episode(run, make_method_explorer("frontier", config, seed=0), max_time=800)
    assert result.metrics.completeness >= 0.95, result.to_dict()

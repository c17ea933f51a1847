"""OccupancyGrid: hand-computed ray integration, known area, growth, ROS map round trip."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from PIL import Image

from pulslam.errors import InvalidArgumentError
from pulslam.slam.config import GridConfig
from pulslam.slam.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from pulslam.types import Scan

L_FREE, L_OCC = -0.4, 0.85


def small_grid(**kwargs: object) -> OccupancyGrid:
    """10×10 cells of 0.1 m with cell (0, 0) at [0, 0.1) × [0, 0.1)."""
    kw = {"grow": False} | kwargs
    return OccupancyGrid(0.1, (0.0, 0.0), (10, 10), l_free=L_FREE, l_occ=L_OCC, **kw)


def beams(ranges: list[float], angles: list[float], range_max: float = 3.5) -> Scan:
    return Scan(
        np.array(ranges, float), np.array(angles, float), range_min=0.01, range_max=range_max
    )


def cells(mask: np.ndarray) -> set[tuple[int, int]]:
    return {(int(r), int(c)) for r, c in zip(*np.nonzero(mask), strict=True)}


def test_single_beam_along_x_frees_cells_before_the_hit_and_marks_the_hit() -> None:
    g = small_grid()
    # Sensor at (0.05, 0.05), beam along +x ending at (0.55, 0.05), i.e. in cell (0, 5).
    area = g.integrate(beams([0.5], [0.0]), np.array([0.05, 0.05, 0.0]))
    assert cells(g.free_mask()) == {(0, c) for c in range(5)}
    assert cells(g.occupied_mask()) == {(0, 5)}
    assert area == pytest.approx(6 * 0.01)
    assert g.known_area == pytest.approx(0.06)
    assert g.known_cells == 6
    np.testing.assert_allclose(g.log_odds[0, :6], [L_FREE] * 5 + [L_OCC], rtol=1e-6)
    assert g.state()[0, 5] == OCCUPIED and g.state()[0, 0] == FREE
    assert g.state()[1, 0] == UNKNOWN
    assert np.count_nonzero(g.state() != UNKNOWN) == 6
    np.testing.assert_allclose(g.probabilities()[0, 5], 1 / (1 + math.exp(-L_OCC)), rtol=1e-6)
    assert g.probabilities()[5, 5] == 0.5


def test_oblique_beam_visits_exactly_the_cells_the_segment_crosses() -> None:
    g = small_grid()
    # From (0.05, 0.02) to (0.35, 0.22): slope 2/3 crosses y = 0.1 at x = 0.17 and y = 0.2 at
    # x = 0.32, so the segment passes (0,0) (0,1) (1,1) (1,2) (1,3) and ends in (2,3).
    r = math.hypot(0.3, 0.2)
    g.integrate(beams([r], [math.atan2(0.2, 0.3)]), np.array([0.05, 0.02, 0.0]))
    assert cells(g.free_mask()) == {(0, 0), (0, 1), (1, 1), (1, 2), (1, 3)}
    assert cells(g.occupied_mask()) == {(2, 3)}


def test_beam_angle_is_relative_to_the_robot_heading() -> None:
    g = small_grid()
    # Heading +90°, beam at −90° in the robot frame points along world +x.
    g.integrate(beams([0.5], [-math.pi / 2]), np.array([0.05, 0.05, math.pi / 2]))
    assert cells(g.free_mask()) == {(0, c) for c in range(5)}
    assert cells(g.occupied_mask()) == {(0, 5)}


def test_no_return_clears_free_space_up_to_range_max_only() -> None:
    g = small_grid()
    # inf along +y with range_max 0.3 m: free up to y = 0.35 → rows 0..3, nothing occupied.
    # A finite reading beyond range_max (0.9 m, like Intel's 81.83 m "no return") does the same.
    g.integrate(
        beams([math.inf, 0.9], [math.pi / 2, 0.0], range_max=0.3), np.array([0.05, 0.05, 0.0])
    )
    assert cells(g.free_mask()) == {(r, 0) for r in range(4)} | {(0, c) for c in range(4)}
    assert not g.occupied_mask().any()
    assert g.known_cells == 7


def test_grid_max_range_caps_returns_and_free_space() -> None:
    g = small_grid(max_range=0.3)
    # A return at 0.5 m lies beyond the grid's 0.3 m limit: it only clears free space.
    g.integrate(beams([0.5], [0.0]), np.array([0.05, 0.05, 0.0]))
    assert cells(g.free_mask()) == {(0, c) for c in range(4)}
    assert not g.occupied_mask().any()


def test_open_space_scan_knows_about_the_sensor_disc() -> None:
    g = OccupancyGrid(0.05, (-5.0, -5.0), (200, 200), grow=False)
    angles = np.linspace(-math.pi, math.pi, 360, endpoint=False)
    area = g.integrate(Scan(np.full(360, np.inf), angles, range_max=3.5), np.array([0.01, 0.02, 0]))
    disc = math.pi * 3.5**2  # 38.48 m²; 360 beams 6 cm apart at the rim miss a few cells
    assert 0.95 * disc < area < 1.01 * disc
    assert not g.occupied_mask().any()
    assert g.free_mask()[g.world_to_cell([3.0, 0.0])[0], g.world_to_cell([3.0, 0.0])[1]]
    assert not g.observed_mask()[g.world_to_cell([3.7, 0.0])[0], g.world_to_cell([3.7, 0.0])[1]]


def test_nan_and_too_short_readings_are_ignored() -> None:
    g = small_grid()
    scan = Scan(
        np.array([np.nan, 0.05, 0.5]),
        np.array([0.0, 0.0, math.pi / 2]),
        range_min=0.12,
        range_max=3.5,
    )
    g.integrate(scan, np.array([0.05, 0.05, 0.0]))
    assert cells(g.free_mask()) == {(r, 0) for r in range(5)}
    assert cells(g.occupied_mask()) == {(5, 0)}


def test_hits_win_and_each_cell_is_updated_once_per_scan() -> None:
    g = small_grid()
    # Beam 2's ray passes through beam 1's hit cell (0, 5): it must stay at exactly l_occ,
    # and the cells both rays cross get one l_free, not two.
    g.integrate(beams([0.5, 0.8], [0.0, 0.0]), np.array([0.05, 0.05, 0.0]))
    np.testing.assert_allclose(
        g.log_odds[0, :9], [L_FREE] * 5 + [L_OCC] + [L_FREE] * 2 + [L_OCC], rtol=1e-6
    )
    assert g.known_cells == 9


def test_repeated_scans_accumulate_and_clamp_without_new_area() -> None:
    g = small_grid()
    scan, pose = beams([0.5], [0.0]), np.array([0.05, 0.05, 0.0])
    assert g.integrate(scan, pose) == pytest.approx(0.06)
    assert g.integrate(scan, pose) == 0.0
    np.testing.assert_allclose(g.log_odds[0, :6], [2 * L_FREE] * 5 + [2 * L_OCC], rtol=1e-6)
    for _ in range(10):
        g.integrate(scan, pose)
    np.testing.assert_allclose(g.log_odds[0, :6], [-2.0] * 5 + [3.5], rtol=1e-6)
    assert g.known_area == pytest.approx(0.06)
    assert g.scans_integrated == 12


def test_dense_scan_matches_a_sampled_reference_and_known_area_counts_cells() -> None:
    rng = np.random.default_rng(7)
    g = OccupancyGrid(0.05, (-2.0, -2.0), (80, 80), grow=False)
    ranges = rng.uniform(0.3, 1.8, 40)
    angles = np.sort(rng.uniform(-math.pi, math.pi, 40))
    pose = np.array([0.013, -0.021, 0.4])
    total = g.integrate(Scan(ranges, angles, range_min=0.1, range_max=1.9), pose)
    # Reference: cells of points sampled every 20 µm along each ray (before its end point).
    hit_cells, ray_cells = set(), set()
    for r, a in zip(ranges, angles, strict=True):
        d = np.array([math.cos(a + pose[2]), math.sin(a + pose[2])])
        pts = pose[:2] + np.arange(0.0, r, 2e-5)[:, None] * d
        ray_cells |= {tuple(rc) for rc in np.unique(g.world_to_cell(pts), axis=0).tolist()}
        hit_cells.add(tuple(g.world_to_cell(pose[:2] + r * d).tolist()))
    assert cells(g.occupied_mask()) == hit_cells
    assert cells(g.free_mask()) == ray_cells - hit_cells
    assert g.known_cells == len(hit_cells | ray_cells)
    assert total == pytest.approx(g.known_cells * 0.05**2)
    assert g.known_area == pytest.approx(np.count_nonzero(g.observed_mask()) * 0.05**2)


def test_growth_shifts_origin_by_whole_cells_and_keeps_every_cell() -> None:
    g = small_grid(grow=True, grow_margin=0.0)
    g.integrate(beams([0.5], [0.0]), np.array([0.05, 0.05, 0.0]))
    before = g.state().copy()
    # A beam towards −x ending at x = −0.45 leaves the grid on the left.
    g.integrate(beams([0.5], [math.pi]), np.array([0.05, 0.05, 0.0]))
    rows, cols = g.shape
    assert cols > 10 and rows == 10  # only the left side grew
    shift = round(-g.origin[0] / 0.1)
    assert g.origin[0] == pytest.approx(-shift * 0.1) and g.origin[1] == 0.0
    # The old cells are exactly where they were in world coordinates.
    np.testing.assert_array_equal(
        g.state()[:, shift : shift + 10][before != UNKNOWN], before[before != UNKNOWN]
    )
    hit = g.world_to_cell(np.array([-0.45, 0.05]))
    assert g.state()[hit[0], hit[1]] == OCCUPIED
    assert g.known_cells == 6 + 5  # (0,0) was already known
    assert g.extent[0] <= -0.45


def test_without_growth_beams_leaving_the_grid_are_cut() -> None:
    g = small_grid()
    g.integrate(beams([0.5], [math.pi]), np.array([0.05, 0.05, 0.0]))
    assert g.shape == (10, 10)
    assert cells(g.free_mask()) == {(0, 0)}
    assert not g.occupied_mask().any()


def test_growth_in_every_direction_keeps_the_map() -> None:
    g = OccupancyGrid(0.05, (-1.0, -1.0), (40, 40))
    angles = np.linspace(-math.pi, math.pi, 360, endpoint=False)
    # Generic (not cell-aligned) geometry: no end point lies within round-off of a cell edge.
    scan = Scan(np.full(360, 2.9863), angles, range_max=3.5)
    ref = OccupancyGrid(0.05, (-10.0, -10.0), (400, 400), grow=False)
    for pose in ([0.0123, 0.0371, 0.0], [1.0111, 0.5077, 0.3]):
        g.integrate(scan, np.array(pose))
        ref.integrate(scan, np.array(pose))
    assert g.known_cells == ref.known_cells
    # Compare the same world cells in both grids.
    off = np.round((g.origin - ref.origin) / 0.05).astype(int)
    r0, c0 = off[1], off[0]
    h, w = g.shape
    np.testing.assert_array_equal(g.state(), ref.state()[r0 : r0 + h, c0 : c0 + w])


def test_growth_beyond_max_cells_is_refused_and_counted() -> None:
    g = small_grid(grow=True, grow_margin=0.0, max_cells=150)
    # Growing left to x = −0.45 needs 10 × (10 + 5 + 10 // 4) = 170 cells > 150: refused.
    g.integrate(beams([0.5], [math.pi]), np.array([0.05, 0.05, 0.0]))
    assert g.shape == (10, 10) and g.refused_growths == 1
    assert cells(g.free_mask()) == {(0, 0)}  # the part inside is still mapped
    g.integrate(beams([0.5], [0.0]), np.array([0.05, 0.05, 0.0]))
    assert g.refused_growths == 1 and g.known_cells == 6


def test_clear_then_reintegrate_reproduces_the_map() -> None:
    g = small_grid()
    scans = [beams([0.5], [0.0]), beams([0.3, 0.4], [math.pi / 2, 0.2])]
    poses = np.array([[0.05, 0.05, 0.0], [0.15, 0.25, 0.1]])
    g.integrate_many(scans, poses)
    first = g.log_odds.copy()
    snapshot = g.copy()
    g.clear()
    assert g.known_area == 0.0 and not g.observed_mask().any() and not g.log_odds.any()
    g.integrate_many(scans, poses)
    np.testing.assert_array_equal(g.log_odds, first)
    # The copy is independent of the original.
    snapshot.integrate(beams([0.5], [0.0]), np.array([0.05, 0.05, 0.0]))
    np.testing.assert_array_equal(g.log_odds, first)


def test_world_cell_conversion() -> None:
    g = OccupancyGrid(0.5, (-1.0, 2.0), (4, 6))
    np.testing.assert_array_equal(
        g.world_to_cell([[-1.0, 2.0], [0.74, 3.9], [-1.01, 1.99]]), [[0, 0], [3, 3], [-1, -1]]
    )
    np.testing.assert_allclose(g.cell_to_world([[0, 0], [3, 5]]), [[-0.75, 2.25], [1.75, 3.75]])
    assert g.extent == (-1.0, 2.0, 2.0, 4.0)
    np.testing.assert_array_equal(g.contains([[0.0, 3.0], [2.0, 3.0]]), [True, False])


def test_from_config_centres_a_snapped_grid_on_the_pose() -> None:
    g = OccupancyGrid.from_config(GridConfig(resolution=0.1, initial_size=2.0), (1.23, -0.47))
    assert g.shape == (20, 20)
    np.testing.assert_allclose(g.origin, [0.2, -1.5])
    np.testing.assert_allclose(g.origin / 0.1, np.round(g.origin / 0.1), atol=1e-9)


def test_ros_map_round_trip(tmp_path) -> None:
    g = OccupancyGrid(0.1, (-0.3, 0.2), (6, 8), grow=False)
    g.integrate(beams([0.45, 0.25], [0.0, math.pi / 2]), np.array([0.0, 0.25, 0.0]))
    pgm, yml = g.save_ros_map(tmp_path / "maps" / "map")
    assert pgm.name == "map.pgm" and yml.name == "map.yaml"
    meta = yaml.safe_load(yml.read_text())
    assert meta["image"] == "map.pgm"
    assert meta["resolution"] == 0.1
    assert meta["origin"] == [-0.3, 0.2, 0.0]
    assert meta["negate"] == 0 and meta["mode"] == "trinary"
    assert meta["occupied_thresh"] == 0.65 and meta["free_thresh"] == 0.196
    img = np.array(Image.open(yml.parent / meta["image"]))
    assert img.shape == (6, 8) and img.dtype == np.uint8
    # map_server: p = (255 − pixel)/255; top image row = highest y.
    p = (255 - np.flipud(img).astype(float)) / 255.0
    decoded = np.full(img.shape, UNKNOWN, np.int8)
    decoded[p > meta["occupied_thresh"]] = OCCUPIED
    decoded[p < meta["free_thresh"]] = FREE
    np.testing.assert_array_equal(decoded, g.state())
    assert (decoded == OCCUPIED).sum() == 2 and (decoded == FREE).sum() > 0


def test_bad_arguments_raise() -> None:
    with pytest.raises(InvalidArgumentError, match="resolution"):
        OccupancyGrid(0.0)
    with pytest.raises(InvalidArgumentError, match="l_min"):
        OccupancyGrid(l_free=0.2)
    g = small_grid()
    with pytest.raises(InvalidArgumentError, match="ranges"):
        g.integrate(Scan(np.ones(3), np.zeros(2)), np.zeros(3))
    with pytest.raises(InvalidArgumentError, match="non-finite pose"):
        g.integrate(beams([0.5], [0.0]), np.array([np.nan, 0.0, 0.0]))


def test_saved_map_loads_as_a_world_with_the_same_cells(tmp_path) -> None:
    from pulslam.sims import Simulator, load_world
    from pulslam.slam.backends import OracleBackend

    sim = Simulator(load_world("env1"), seed=0)
    first = sim.reset()
    backend = OracleBackend()
    backend.reset(first.true_pose, scan=first.scan)
    for k in range(40):
        step = sim.step(0.2, 0.1 if k % 10 < 5 else -0.1)
        backend.update(step.scan, step.odometry, step.true_pose)
    grid = backend.grid
    _, yml = grid.save_ros_map(tmp_path / "map")
    world = load_world(yml)
    assert world.resolution == grid.resolution
    np.testing.assert_array_equal(world.origin, grid.origin)
    # The loader blocks occupied and unknown cells; the free ones are exactly the map's free.
    np.testing.assert_array_equal(world.occupancy, grid.state() != FREE)
    assert grid.occupied_mask().sum() > 100 and grid.free_mask().sum() > 1000


def _room_scans(n: int, rng: np.random.Generator) -> list[Scan]:
    angles = np.linspace(-math.pi, math.pi, 90, endpoint=False)
    return [Scan(rng.uniform(0.3, 1.2, 90), angles, range_min=0.01, range_max=1.5)
            for _ in range(n)]


def test_region_rebuild_equals_a_full_rebuild_inside_the_box_and_keeps_the_rest() -> None:
    rng = np.random.default_rng(3)
    scans = _room_scans(6, rng)
    old = np.array([[1.0 + 0.6 * k, 1.0 + 0.1 * k, 0.1 * k] for k in range(6)])
    new = old.copy()
    new[4:] += [0.12, -0.08, 0.05]  # a closure moves the last two keyframes
    grid = OccupancyGrid(0.05, (0.0, 0.0), (80, 120), grow=False)
    grid.integrate_many(scans, old)
    before = grid.log_odds.copy()
    full = OccupancyGrid(0.05, (0.0, 0.0), (80, 120), grow=False)
    full.integrate_many(scans, new)

    box = (2.5, 5.9, 0.0, 3.9)  # the moved scans' reach (x from 3.4 - 0.9 … 4.0 + 1.5 + …)
    grid.rebuild_region(scans, new, box)

    inside = np.zeros(grid.shape, dtype=bool)
    inside[0:78, 50:118] = True  # rows 0 … 3.9 m, columns 2.5 … 5.9 m
    np.testing.assert_array_equal(grid.log_odds[inside], full.log_odds[inside])
    np.testing.assert_array_equal(grid.observed_mask()[inside], full.observed_mask()[inside])
    np.testing.assert_array_equal(grid.log_odds[~inside], before[~inside])
    assert grid.known_cells == int(grid.observed_mask().sum())
    # Later scans still update the rebuilt cells once each.
    grid.integrate(scans[0], new[5])
    assert grid.known_cells == int(grid.observed_mask().sum())


def test_region_rebuild_refuses_a_bad_box_and_ignores_one_outside_the_grid() -> None:
    grid = small_grid()
    grid.integrate(beams([0.5], [0.0]), np.array([0.05, 0.05, 0.0]))
    before = grid.log_odds.copy()
    with pytest.raises(InvalidArgumentError, match="region box"):
        grid.rebuild_region([], np.zeros((0, 3)), (1.0, 0.0, 0.0, 1.0))
    grid.rebuild_region([], np.zeros((0, 3)), (5.0, 6.0, 5.0, 6.0))
    np.testing.assert_array_equal(grid.log_odds, before)

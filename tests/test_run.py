"""ExplorationRun: per-step c_t, Δc_t, d_t, f(Σ) and the episode metrics, on real parts."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _worlds import box_world, two_rooms

from pulslam.config import load_config
from pulslam.errors import InvalidArgumentError, UnknownNameError
from pulslam.run import ExplorationRun


def test_reset_report() -> None:
    run = ExplorationRun(two_rooms(), "oracle", seed=0)
    rep = run.reset()
    assert rep.step == 0 and rep.delta_area == 0.0 and rep.distance == 0.0
    np.testing.assert_array_equal(rep.true_pose, [0.5, 1.0, 0.0])
    assert rep.time == 0.0
    # the first scan is mapped at reset
    assert run.grid.known_area > 0
    assert rep.coverage == pytest.approx(run.grid.known_area / run.world.free_area)
    assert run.true_path.shape == (1, 3) and run.estimated_path.shape == (1, 3)


def test_step_quantities_match_their_definitions() -> None:
    run = ExplorationRun(two_rooms(), "odometry", seed=3)
    rep0 = run.reset()
    known0 = run.grid.known_area
    total_delta = 0.0
    prev = rep0
    for k in range(25):
        rep = run.step(0.2, 0.4 if k % 10 > 6 else 0.0)
        total_delta += rep.delta_area
        # Δc_t: the SLAM grid's known area difference (m²)
        assert rep.delta_area >= 0.0
        # d_t: distance between consecutive SLAM estimates
        d = math.hypot(*(rep.estimate.pose[:2] - prev.estimate.pose[:2]))
        assert rep.distance == pytest.approx(d, abs=1e-15)
        # c_t: known area / world free area, clipped to 1
        assert rep.coverage == pytest.approx(min(run.grid.known_area / run.world.free_area, 1.0))
        assert rep.d_opt == run.backend.d_optimality()
        assert rep.step == k + 1 and rep.time == pytest.approx(0.2 * (k + 1))
        prev = rep
    assert total_delta == pytest.approx(run.grid.known_area - known0, abs=1e-12)
    assert run.true_path.shape == (26, 3) and run.estimated_path.shape == (26, 3)
    # the odometry backend's estimate drifts from the truth
    assert not np.allclose(run.estimated_path, run.true_path)


def test_metrics() -> None:
    run = ExplorationRun(two_rooms(), "oracle", seed=0)
    run.reset()
    for _ in range(10):
        run.step(0.2, 0.0)  # 10 × 0.2 s × 0.2 m/s = 0.4 m along +x
    m = run.metrics()
    assert m.steps == 10 and m.time_s == pytest.approx(2.0)
    assert m.path_m == pytest.approx(0.4, rel=1e-9)
    assert m.collisions == 0
    assert m.ate_rmse == 0.0  # the oracle is the truth
    # completeness by hand: world free cells whose centre falls in a SLAM cell observed
    # (default "observed") or marked free ("free")
    rows, cols = np.nonzero(run.world.free_mask)
    centres = run.world.cell_to_world(np.stack((rows, cols), axis=-1))
    rc = run.grid.world_to_cell(centres)
    observed = run.grid.observed_mask()[rc[:, 0], rc[:, 1]]
    free = run.grid.free_mask()[rc[:, 0], rc[:, 1]]
    assert m.completeness == pytest.approx(np.count_nonzero(observed) / len(rows))
    assert m.completeness_free == pytest.approx(np.count_nonzero(free) / len(rows))
    assert run.completeness("free") == m.completeness_free
    # free cells are observed cells, and wall-straddling cells are observed but not free
    assert m.completeness_free < m.completeness
    # the left room is seen, the right room mostly not: about half complete
    assert 0.3 < m.completeness_free < m.completeness < 0.8
    strict = ExplorationRun(two_rooms(), "oracle", seed=0,
                            config=load_config(overrides=["metrics.completeness=free"]))
    strict.reset()
    for _ in range(10):
        strict.step(0.2, 0.0)
    assert strict.metrics().completeness == pytest.approx(m.completeness_free)
    with pytest.raises(InvalidArgumentError, match="completeness mode"):
        run.completeness("seen")


def test_ate_of_dead_reckoning_is_positive() -> None:
    run = ExplorationRun(two_rooms(), "odometry", seed=1)
    run.reset()
    for _ in range(20):
        run.step(0.2, 0.4)
    traj = run.backend.trajectory()
    err = traj[:, :2] - run.true_path[:, :2]
    assert run.metrics().ate_rmse == pytest.approx(np.sqrt(np.mean(np.sum(err**2, axis=1))))
    assert run.metrics().ate_rmse > 0


def test_collision_is_counted() -> None:
    run = ExplorationRun(box_world(start=(1.1, 0.75, 0.0)), "oracle", seed=0)
    run.reset()
    hits = [run.step(0.2, 0.0).collided for _ in range(12)]
    assert any(hits)
    assert run.metrics().collisions == sum(hits)
    # stopped at the wall: x + radius is at the inner wall face (x = 1.45 m)
    assert run.true_pose[0] + run.world.robot_radius == pytest.approx(1.45, abs=2e-3)


def test_same_seed_same_run_different_seed_differs() -> None:
    def drive(seed: int) -> np.ndarray:
        run = ExplorationRun(two_rooms(), "odometry", seed=seed)
        run.reset()
        for k in range(15):
            run.step(0.2, 0.4 * ((k // 5) % 2))
        return np.hstack([run.estimated_path, run.true_path])

    np.testing.assert_array_equal(drive(7), drive(7))
    assert not np.array_equal(drive(7), drive(8))


def test_reset_seed_and_start() -> None:
    run = ExplorationRun(two_rooms(), "odometry", seed=0)
    run.reset(seed=5)
    a = [run.step(0.2, 0.0).estimate.pose.copy() for _ in range(5)]
    run.reset(seed=5)
    b = [run.step(0.2, 0.0).estimate.pose.copy() for _ in range(5)]
    np.testing.assert_array_equal(a, b)
    rep = run.reset(start=np.array([3.0, 1.0, math.pi / 2]))
    np.testing.assert_allclose(rep.true_pose, [3.0, 1.0, math.pi / 2])
    assert rep.step == 0 and run.metrics().path_m == 0.0


def test_errors() -> None:
    with pytest.raises(UnknownNameError, match="env1"):
        ExplorationRun("no_such_world", "oracle")
    with pytest.raises(UnknownNameError, match="oracle"):
        ExplorationRun(two_rooms(), "no_such_backend")
    run = ExplorationRun(two_rooms(), "oracle")
    with pytest.raises(InvalidArgumentError, match="reset"):
        run.step(0.2, 0.0)
    run.reset()
    with pytest.raises(InvalidArgumentError, match="omega"):
        run.step(0.2, math.nan)
    with pytest.raises(InvalidArgumentError, match="start pose"):
        run.reset(start=np.array([0.0, 0.0, 0.0]))  # inside the wall

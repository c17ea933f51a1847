"""SLAM faults in the loop: the episode goes on or ends with a named reason, never an exception.

The simulator's faults (``pulslam.sims.config``: whole-sector lidar dropouts, a frozen lidar
repeating one scan, wheel-slip bursts the encoders do not see, and ``Simulator.kidnap``, a
teleport the odometry does not see) drive the real environment with the ``gtsam`` and
``odometry`` backends. Every step must return finite estimates and covariances; every episode
end must carry a reason from the env's documented set. The frozen lidar is the case LSD's
lidar detector exists for: it must end the episode with ``"lidar_static"`` after ``Ω`` frames.

How the faults are generated is tested by the simulator's owner (``tests/sims/
test_simulator.py``); here they meet SLAM, LSD and the explorers.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from pulslam.env import ExplorationEnv
from pulslam.explore.base import make_explorer
from pulslam.explore.runner import run_episode
from pulslam.run import ExplorationRun

BACKENDS = ("gtsam", "odometry")
ENV_REASONS = {"collision", "lidar_static", "map_stagnation", "success"}
EPISODE_REASONS = {"finished", "timeout", "collision", "stuck", "map_stagnation",
                   "lidar_static"}
# α = 0.99999: ordinary driving never looks static (the paper's 0.98 fires after ~10 frames of
# normal motion, docs/environment.md), so a lidar_static end is the fault's doing.
STRICT_LSD = ["lsd.alpha=0.99999"]
TAU = 2 * math.pi

FAULTS: dict[str, list[str]] = {
    "sector-dropouts": ["sim.lidar.faults.sector_probability=0.5"],
    "blind-lidar": ["sim.lidar.faults.sector_probability=1.0",
                    f"sim.lidar.faults.sector_width={TAU}"],
    "beam-dropouts": ["sim.lidar.faults.beam_dropout=0.5"],
    "frozen-lidar": ["sim.lidar.faults.freeze_probability=0.3",
                     "sim.lidar.faults.freeze_steps=15"],
    "slip-bursts": ["sim.robot.slip.probability=0.2", "sim.robot.slip.steps=5",
                    "sim.robot.slip.factor=0.9"],
    "everything": ["sim.lidar.faults.sector_probability=0.3",
                   "sim.lidar.faults.beam_dropout=0.2",
                   "sim.lidar.faults.freeze_probability=0.05",
                   "sim.robot.slip.probability=0.1"],
}


def wall_follower(lidar: np.ndarray, rng: np.random.Generator) -> int:
    """Forward unless the front is within ~0.45 m, then turn to the clearer side; 20 % random."""
    if rng.random() < 0.2:
        return int(rng.integers(3))
    if min(lidar[0], lidar[1], lidar[-1]) * 3.5 > 0.45:
        return 0
    half = lidar.shape[0] // 2
    return 1 if lidar[1:half].mean() >= lidar[half + 1:].mean() else 2


def drive(env: ExplorationEnv, steps: int, seed: int = 0,
          each: Any = None) -> list[tuple[int, str]]:
    """``steps`` steps, resetting on every episode end; returns ``(step, reason)`` of the ends.

    Asserts on every step: finite estimated pose and covariance, a named reason on a
    terminating step and none otherwise.
    """
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    ends: list[tuple[int, str]] = []
    for i in range(steps):
        if each is not None:
            each(i, env)
        obs, reward, terminated, truncated, info = env.step(wall_follower(obs["lidar"], rng))
        assert math.isfinite(reward)
        assert np.all(np.isfinite(info["estimated_pose"])), (i, info["estimated_pose"])
        assert np.all(np.isfinite(info["covariance"])), (i, info["covariance"])
        assert not truncated
        if terminated:
            assert info["termination_reason"] in ENV_REASONS, info["termination_reason"]
            ends.append((info["step"], info["termination_reason"]))
            obs, _ = env.reset()
        else:
            assert info["termination_reason"] is None
    return ends


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("fault", list(FAULTS))
def test_fault_never_raises(fault: str, backend: str) -> None:
    env = ExplorationEnv("env1", backend=backend, overrides=[*STRICT_LSD, *FAULTS[fault]],
                         seed=1)
    drive(env, 120, seed=1)


@pytest.mark.parametrize("backend", BACKENDS)
def test_frozen_lidar_fires_lsd_lidar_static(backend: str) -> None:
    """Every scan frozen (a freeze of 50 frames starting right away): LSD's lidar detector sees
    cos = 1 and ends the episode after Ω = 10 frames; without the fault it never fires."""
    frozen = ExplorationEnv("env1", backend=backend, seed=2, overrides=[
        *STRICT_LSD, "sim.lidar.faults.freeze_probability=1.0",
        "sim.lidar.faults.freeze_steps=50"])
    ends = drive(frozen, 35, seed=2)
    assert ends[:3] == [(10, "lidar_static")] * 3
    assert frozen.lsd.lidar.omega == 10
    healthy = ExplorationEnv("env1", backend=backend, seed=2, overrides=STRICT_LSD)
    assert all(reason != "lidar_static" for _, reason in drive(healthy, 35, seed=2))


@pytest.mark.parametrize("backend", BACKENDS)
def test_blind_lidar_looks_like_open_space_and_goes_on(backend: str) -> None:
    """No return on any beam (a 360° dropout every scan): ŝ_t is all ones, the backends run
    on odometry alone, and with LSD off the episode simply goes on."""
    env = ExplorationEnv("env1", backend=backend, seed=3, lsd=False,
                         overrides=FAULTS["blind-lidar"])
    obs, _ = env.reset(seed=3)
    assert np.all(obs["lidar"] == 1.0)
    ends = drive(env, 60, seed=3)
    assert all(reason == "collision" for _, reason in ends)
    assert np.all(env.run.last.scan.ranges == np.inf)


@pytest.mark.parametrize("backend", BACKENDS)
def test_slip_bursts_make_odometry_overestimate_the_path(backend: str) -> None:
    """During a burst the robot moves 10 % of the command while the encoders report all of it:
    dead reckoning must come out longer than the true path; nothing raises."""
    env = ExplorationEnv("env1", backend=backend, seed=4, lsd=False,
                         overrides=FAULTS["slip-bursts"])
    drive(env, 150, seed=4)
    run = env.run
    true_len = float(np.sum(np.linalg.norm(np.diff(run.true_path[:, :2], axis=0), axis=1)))
    est = run.estimated_path[:, :2]
    est_len = float(np.sum(np.linalg.norm(np.diff(est, axis=0), axis=1)))
    assert true_len > 0.5
    assert est_len > 1.2 * true_len


def _far_free_pose(world: Any, from_xy: np.ndarray, min_distance: float) -> np.ndarray:
    x0, x1, y0, y1 = world.extent
    for x in np.arange(x0 + 0.3, x1 - 0.3, 0.25):
        for y in np.arange(y0 + 0.3, y1 - 0.3, 0.25):
            if (math.hypot(x - from_xy[0], y - from_xy[1]) >= min_distance
                    and world.is_free_pose(x, y, radius=0.3)):
                return np.array([x, y, 1.0])
    raise AssertionError("no free pose far enough")


@pytest.mark.parametrize("backend", BACKENDS)
def test_kidnapped_robot_goes_on(backend: str) -> None:
    """A teleport by ≥ 1.5 m the odometry never sees: the estimate stays finite, the episode
    goes on or ends with a named reason; the odometry backend is left ≥ 1 m off."""
    env = ExplorationEnv("env1", backend=backend, seed=5, lsd=False)
    jump: dict[str, float] = {}

    def kidnap(i: int, env: ExplorationEnv) -> None:
        if i == 30:
            here = env.run.sim.pose
            target = _far_free_pose(env.world, here[:2], 1.5)
            env.run.sim.kidnap(target)
            jump["distance"] = float(np.hypot(*(target[:2] - here[:2])))

    ends = drive(env, 90, seed=5, each=kidnap)
    assert jump["distance"] >= 1.5
    assert ends == [] and env.run.steps == 90  # this seed drives on through the jump
    if backend == "odometry":
        error = np.hypot(*(env.run.sim.pose[:2] - env.run.last.estimate.pose[:2]))
        assert error >= 1.0


@pytest.mark.parametrize("method", ["frontier", "rrt"])
def test_explorer_episode_under_every_fault(method: str) -> None:
    """A frontier / RRT episode on gtsam with dropouts, freezes and slip: a named end."""
    from pulslam.config import load_config

    config = load_config(overrides=FAULTS["everything"])
    run = ExplorationRun("env1", "gtsam", config, seed=6)
    run.reset(seed=6)
    result = run_episode(run, make_explorer(method, config, seed=6), max_time=20.0)
    assert result.termination_reason in EPISODE_REASONS
    assert np.all(np.isfinite(run.backend.trajectory()))
    assert 0.0 <= result.metrics.completeness <= 1.0


def test_soak_benchmark_fast_variant() -> None:
    """``benchmarks/soak.py`` on 1,500 steps (the full 200,000 is run by hand): no exception,
    episodes counted by named reason, one row per block, bounded memory."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "benchmarks" / "soak.py"
    spec = importlib.util.spec_from_file_location("soak", path)
    assert spec is not None and spec.loader is not None
    soak = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(soak)
    result = soak.soak(1500, 500, "env1", "gtsam", 0, 0.2, ["lsd.alpha=0.9995"])
    assert result["exceptions"] == 0
    assert [b["end_step"] for b in result["blocks"]] == [500, 1000, 1500]
    assert result["episodes"] == sum(result["episodes_by_reason"].values()) >= 1
    assert set(result["episodes_by_reason"]) <= ENV_REASONS | {"time_limit"}
    assert result["rss_growth_mb"] < 50.0

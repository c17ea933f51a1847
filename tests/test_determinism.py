"""Determinism: every method × every SLAM backend, same seed → bit-identical episode.

For frontier, RRT and a policy (an SB3 zip of the paper's network, seeded weights) on the
oracle, odometry and gtsam backends, two 10 s episodes with the same seed give identical true
trajectories, estimated trajectories, final maps and metrics (``==`` on floats, no tolerance),
and another seed gives another episode.

Related tests elsewhere (not repeated here):

* ``tests/test_evaluate.py::test_jobs_two_equals_jobs_one`` — ``--jobs 1`` and ``--jobs 2``
  write identical tables; ``test_ray_executor_writes_the_same_table`` — Ray too.
* ``tests/test_env.py::test_same_seed_same_episode_different_seed_differs`` — the gymnasium
  env per backend; ``tests/test_run.py::test_same_seed_same_run_different_seed_differs``.
* ``tests/sims/test_simulator.py::test_same_seed_gives_identical_runs`` — the simulator.
* ``tests/slam/test_backends.py::test_seeded_runs_are_identical`` — the backends.
* ``tests/explore/test_explorers.py::test_same_seed_same_trajectory`` (frontier/RRT, odometry)
  and ``tests/explore/test_policy.py::test_seeded_rollouts_are_equal`` (policy, oracle).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pulslam.config import load_config
from pulslam.explore.base import make_explorer
from pulslam.explore.runner import run_episode
from pulslam.run import ExplorationRun

METHODS = ("frontier", "rrt", "policy")
BACKENDS = ("oracle", "odometry", "gtsam")
MAX_TIME = 10.0  # simulated seconds: 50 steps


def save_untrained_policy(folder: Path, seed: int) -> Path:
    """A genuine SB3 ``model.zip`` of the paper's network (seeded initial weights, no training)
    with the ``config.yaml`` the policy explorer needs beside it; seconds instead of a run."""
    import yaml
    from stable_baselines3 import PPO

    from pulslam.config import PulslamConfig
    from pulslam.env import ExplorationEnv
    from pulslam.policy_net import paper_policy_kwargs

    folder.mkdir(parents=True, exist_ok=True)
    model = PPO("MultiInputPolicy", ExplorationEnv("env1", backend="oracle"), n_steps=64,
                batch_size=64, policy_kwargs=paper_policy_kwargs(), seed=seed, device="cpu")
    model.save(folder / "model.zip")
    (folder / "config.yaml").write_text(yaml.safe_dump(PulslamConfig().model_dump(mode="json")))
    return folder


@pytest.fixture(scope="module")
def policy_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return save_untrained_policy(tmp_path_factory.mktemp("determinism") / "policy", seed=1)


def _episode(method: str, backend: str, seed: int, policy: Path | None) -> dict[str, Any]:
    config = load_config()
    kwargs: dict[str, Any] = {"model": policy} if method == "policy" else {}
    explorer = make_explorer(method, config, seed=seed, **kwargs)
    run = ExplorationRun("env1", backend, config, seed=seed)
    run.reset(seed=seed)
    result = run_episode(run, explorer, max_time=MAX_TIME)
    metrics = result.to_dict()
    for timing in ("wall_seconds", "explorer_seconds"):
        metrics.pop(timing)
    return {
        "true_path": run.true_path.copy(),
        "estimated": np.asarray(run.backend.trajectory(), dtype=np.float64).copy(),
        "grid": run.grid.state().copy(),
        "metrics": metrics,
    }


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("method", METHODS)
def test_same_seed_bit_identical_episode(method: str, backend: str, policy_dir: Path) -> None:
    policy = policy_dir if method == "policy" else None
    a = _episode(method, backend, 21, policy)
    b = _episode(method, backend, 21, policy)
    assert a["true_path"].shape[0] > 1  # the robot moved
    assert np.array_equal(a["true_path"], b["true_path"])
    assert np.array_equal(a["estimated"], b["estimated"])
    assert np.array_equal(a["grid"], b["grid"])
    assert a["metrics"] == b["metrics"]  # exact float equality, incl. ATE and completeness
    if backend != "oracle":
        assert a["metrics"]["ate_rmse"] > 0.0  # an estimating backend: the test has teeth


@pytest.mark.parametrize("backend", ["odometry", "gtsam"])
def test_other_seed_other_episode(backend: str) -> None:
    a = _episode("frontier", backend, 21, None)
    c = _episode("frontier", backend, 22, None)
    assert not (a["true_path"].shape == c["true_path"].shape
                and np.array_equal(a["true_path"], c["true_path"]))

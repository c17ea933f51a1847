"""WorkerPoolVecEnv: blocks of envs per worker process give the same rollouts as one process."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv

from pulslam.errors import InvalidArgumentError
from pulslam.training.worker_pool import WorkerPoolVecEnv, worker_blocks


class CountingEnv(gym.Env):
    """A seeded random walk that ends after a seed-dependent number of steps."""

    observation_space = gym.spaces.Dict({
        "position": gym.spaces.Box(-np.inf, np.inf, (2,), np.float32),
        "clock": gym.spaces.Box(0, np.inf, (1,), np.float32),
    })
    action_space = gym.spaces.Discrete(3)

    def __init__(self, index: int) -> None:
        self.index = index
        self.label = f"env{index}"

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[Any, dict]:
        super().reset(seed=seed)
        self.t = 0
        self.length = int(self.np_random.integers(3, 8))
        self.position = self.np_random.normal(size=2).astype(np.float32)
        return self._obs(), {"start": self.position.copy()}

    def _obs(self) -> dict[str, np.ndarray]:
        return {"position": self.position.copy(), "clock": np.array([self.t], np.float32)}

    def step(self, action: int) -> tuple[Any, float, bool, bool, dict]:
        self.t += 1
        self.position += (float(action) - 1.0) + 0.1 * self.np_random.normal(size=2).astype(
            np.float32)
        done = self.t >= self.length
        return self._obs(), float(self.position.sum()), done, False, {"t": self.t}

    def double(self, x: int) -> int:
        return 2 * x + self.index


def _fns(n: int) -> list:
    return [lambda i=i: CountingEnv(i) for i in range(n)]


def test_worker_blocks_split_contiguously_and_evenly() -> None:
    assert worker_blocks(5, 2) == [range(0, 3), range(3, 5)]
    assert worker_blocks(8, 2) == [range(0, 4), range(4, 8)]
    assert worker_blocks(3, 3) == [range(0, 1), range(1, 2), range(2, 3)]
    with pytest.raises(InvalidArgumentError, match="n_workers must be a whole number from 1"):
        worker_blocks(2, 3)
    with pytest.raises(InvalidArgumentError, match=r"n_envs \(4\), got 0"):
        worker_blocks(4, 0)


def test_pool_rollout_equals_one_process_rollout() -> None:
    n = 5
    reference = DummyVecEnv(_fns(n))
    pool = WorkerPoolVecEnv(_fns(n), n_workers=2, start_method="fork")
    try:
        for venv in (reference, pool):
            venv.seed(7)
        obs_ref, obs_pool = reference.reset(), pool.reset()
        for a, b in zip(reference.reset_infos, pool.reset_infos, strict=True):
            np.testing.assert_array_equal(a["start"], b["start"])
        rng = np.random.default_rng(0)
        n_done = 0
        for _ in range(25):
            actions = rng.integers(0, 3, size=n)
            for key in obs_ref:
                np.testing.assert_array_equal(obs_ref[key], obs_pool[key])
            obs_ref, rew_ref, done_ref, info_ref = reference.step(actions)
            obs_pool, rew_pool, done_pool, info_pool = pool.step(actions)
            np.testing.assert_array_equal(rew_ref, rew_pool)
            np.testing.assert_array_equal(done_ref, done_pool)
            for a, b in zip(info_ref, info_pool, strict=True):
                assert a["t"] == b["t"]
                if "terminal_observation" in a:  # auto-reset inside the worker
                    np.testing.assert_array_equal(a["terminal_observation"]["position"],
                                                  b["terminal_observation"]["position"])
            n_done += int(done_ref.sum())
        assert n_done >= n  # every env ended an episode and was reset at least once
    finally:
        pool.close()
        reference.close()


def test_pool_reaches_single_envs_by_index() -> None:
    pool = WorkerPoolVecEnv(_fns(5), n_workers=2, start_method="fork")
    try:
        assert pool.get_attr("label") == [f"env{i}" for i in range(5)]
        assert pool.get_attr("label", indices=[4, 1]) == ["env1", "env4"]  # env order
        pool.set_attr("label", "changed", indices=[3])
        assert pool.get_attr("label") == ["env0", "env1", "env2", "changed", "env4"]
        assert pool.env_method("double", 10, indices=[0, 3]) == [20, 23]
        assert pool.has_attr("double")
        assert pool.env_is_wrapped(gym.Wrapper) == [False] * 5
    finally:
        pool.close()
    pool.close()  # a second close is harmless


def test_make_vec_env_with_fewer_workers_gives_the_same_training_rollout() -> None:
    """The real training env (odometry backend, env1) in 3 envs: 2 workers == in-process."""
    from pulslam.config import load_config
    from pulslam.training.envs import EnvSpec, make_vec_env

    spec = EnvSpec(world="env1", backend="odometry", config=load_config())
    pooled = make_vec_env(spec, 3, start_method="fork", n_workers=2)
    local = make_vec_env(spec, 3, n_workers=1)
    try:
        assert isinstance(pooled, WorkerPoolVecEnv)
        assert isinstance(local, DummyVecEnv)
        for venv in (pooled, local):
            venv.seed(3)
        a, b = pooled.reset(), local.reset()
        rng = np.random.default_rng(1)
        for _ in range(30):
            for key in a:
                np.testing.assert_array_equal(a[key], b[key])
            actions = rng.integers(0, pooled.action_space.n, size=3)
            a, rew_a, _, _ = pooled.step(actions)
            b, rew_b, _, _ = local.step(actions)
            np.testing.assert_array_equal(rew_a, rew_b)
    finally:
        pooled.close()
        local.close()


def test_make_vec_env_refuses_more_workers_than_envs() -> None:
    from pulslam.config import load_config
    from pulslam.training.envs import EnvSpec, make_vec_env

    spec = EnvSpec(world="env1", backend="odometry", config=load_config())
    with pytest.raises(InvalidArgumentError, match=r"n_workers .* n_envs \(2\), got 3"):
        make_vec_env(spec, 2, n_workers=3)


def test_train_refuses_bad_n_workers_before_writing_anything(tmp_path) -> None:
    from pulslam.train import train

    out = tmp_path / "run"
    with pytest.raises(InvalidArgumentError, match=r"n_workers .* n_envs \(2\), got 3"):
        train(out, "full", world="env1", backend="odometry", timesteps=64, n_envs=2,
              n_workers=3)
    assert not out.exists()

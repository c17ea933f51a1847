"""Per-env (``train.rollout: async``) PPO rollouts: the same buffer whatever the workers,
transitions in order, log-probabilities and values that are the policy's, a clean stop."""

from __future__ import annotations

import time
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

from pulslam.errors import ConfigError
from pulslam.policy_net import paper_policy_kwargs
from pulslam.training.async_rollout import AsyncRolloutPPO, single_env_stepper
from pulslam.training.callbacks import StopBeforeStep, StopFlag, StopRequested
from pulslam.training.numpy_policy import numpy_actor_critic, sample_category
from pulslam.training.worker_pool import WorkerPoolVecEnv

N_STEPS = 24
GAMMA = 0.9


class ClockEnv(gym.Env):
    """Observation: a seeded random position and the step count; episodes of 3–9 steps,
    cut by a 6-step time limit (so some end terminated, some truncated)."""

    observation_space = gym.spaces.Dict({
        "clock": gym.spaces.Box(0, np.inf, (1,), np.float32),
        "position": gym.spaces.Box(-np.inf, np.inf, (2,), np.float32),
    })
    action_space = gym.spaces.Discrete(3)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[Any, dict]:
        super().reset(seed=seed)
        self.t = 0
        self.length = int(self.np_random.integers(3, 10))
        self.position = self.np_random.normal(size=2).astype(np.float32)
        return self._obs(), {}

    def _obs(self) -> dict[str, np.ndarray]:
        return {"clock": np.array([self.t], np.float32), "position": self.position.copy()}

    def step(self, action: int) -> tuple[Any, float, bool, bool, dict]:
        self.t += 1
        self.position += np.float32(int(action) - 1)
        reward = float(self.position.sum())
        return self._obs(), reward, self.t >= self.length, self.t >= 6, {"raw_reward": reward}


class SlowClockEnv(ClockEnv):
    """:class:`ClockEnv` taking 50 ms per step: a worker cannot finish its rollout before the
    main process has read the rounds that come before a stop request."""

    def step(self, action: int) -> tuple[Any, float, bool, bool, dict]:
        time.sleep(0.05)
        return super().step(action)


def _fns(n: int, env: type[gym.Env] = ClockEnv) -> list:
    return [env for _ in range(n)]


def _model(venv: Any, seed: int = 3) -> AsyncRolloutPPO:
    return AsyncRolloutPPO("MultiInputPolicy", venv, n_steps=N_STEPS, batch_size=16,
                           gamma=GAMMA, seed=seed, device="cpu",
                           policy_kwargs=paper_policy_kwargs([16, 16]))


def _collect(n_envs: int, n_workers: int, callback: BaseCallback | None = None,
             flag: StopFlag | None = None,
             env: type[gym.Env] = ClockEnv) -> tuple[AsyncRolloutPPO, Any]:
    inner = (DummyVecEnv(_fns(n_envs, env)) if n_workers == 1
             else WorkerPoolVecEnv(_fns(n_envs, env), n_workers, start_method="fork"))
    venv = StopBeforeStep(inner, flag) if flag is not None else inner
    model = _model(venv)
    _, cb = model._setup_learn(N_STEPS * n_envs, callback)
    try:
        model.collect_rollouts(model.env, cb, model.rollout_buffer, N_STEPS)
    finally:
        inner.close()
    return model, model.rollout_buffer


def _arrays(buffer: Any) -> dict[str, np.ndarray]:
    out = {f"obs.{k}": v.copy() for k, v in buffer.observations.items()}
    for name in ("actions", "rewards", "episode_starts", "values", "log_probs", "returns",
                 "advantages"):
        out[name] = getattr(buffer, name).copy()
    return out


def test_the_buffer_is_the_same_whatever_the_number_of_workers() -> None:
    _, one = _collect(5, 1)
    reference = _arrays(one)
    for workers in (2, 5):
        _, pooled = _collect(5, workers)
        for name, values in _arrays(pooled).items():
            np.testing.assert_array_equal(values, reference[name], err_msg=name)
    assert len(np.unique(reference["actions"])) == 3  # the policy did sample every action


def test_each_env_column_is_its_own_episode_sequence() -> None:
    model, buffer = _collect(4, 2)
    clock = buffer.observations["clock"][..., 0]
    starts = buffer.episode_starts
    for i in range(4):
        for t in range(1, N_STEPS):
            if starts[t, i]:
                assert clock[t, i] == 0  # a fresh episode
            else:
                assert clock[t, i] == clock[t - 1, i] + 1
    # the first step of the rollout continues from the reset observation
    assert np.all(starts[0] == 1) and np.all(clock[0] == 0)
    assert model.num_timesteps == 4 * N_STEPS


def test_stored_log_probs_and_values_are_the_policys() -> None:
    model, buffer = _collect(3, 2)
    obs = {k: torch.as_tensor(v.reshape(-1, *v.shape[2:])) for k, v in
           buffer.observations.items()}
    actions = torch.as_tensor(buffer.actions.reshape(-1)).long()
    with torch.no_grad():
        values, log_prob, _ = model.policy.evaluate_actions(obs, actions)
    np.testing.assert_allclose(buffer.log_probs.reshape(-1), log_prob.numpy(), atol=1e-5)
    np.testing.assert_allclose(buffer.values.reshape(-1), values.numpy().ravel(), atol=1e-5)


def test_a_truncated_step_is_bootstrapped_with_the_value_of_its_last_observation() -> None:
    seen: list[dict] = []

    class Record(BaseCallback):
        def _on_step(self) -> bool:
            seen.extend(info for done, info in zip(self.locals["dones"], self.locals["infos"],
                                                   strict=True) if done)
            return True

    model, buffer = _collect(3, 2, callback=Record())
    truncated = [info for info in seen if info["TimeLimit.truncated"]]
    terminated = [info for info in seen if not info["TimeLimit.truncated"]]
    assert truncated and terminated
    stored = buffer.rewards.ravel().astype(np.float64)
    for info in terminated:
        assert np.abs(stored - info["raw_reward"]).min() < 1e-6
    for info in truncated:
        with torch.no_grad():
            value = model.policy.predict_values(
                model.policy.obs_to_tensor(info["terminal_observation"])[0])[0, 0].item()
        assert np.abs(stored - (info["raw_reward"] + GAMMA * value)).min() < 1e-5


def test_a_stop_request_leaves_every_env_at_the_same_step() -> None:
    flag = StopFlag()
    holder: dict[str, Any] = {}

    class StopAfter(BaseCallback):
        def _on_step(self) -> bool:
            holder["model"] = self.model
            if self.num_timesteps >= 17:
                flag.requested = True
            return True

    # Slow envs: with instant ones a loaded machine let the workers finish all 24 rounds
    # before the main process read round 5, and the request then came after the rollout.
    with pytest.raises(StopRequested):
        _collect(4, 2, callback=StopAfter(), flag=flag, env=SlowClockEnv)
    model = holder["model"]
    pos = model.rollout_buffer.pos
    assert 5 <= pos < N_STEPS  # 17 steps over 4 envs, then the laggards catch up
    assert model.num_timesteps == 4 * pos
    clock = model.rollout_buffer.observations["clock"][:pos, :, 0]
    assert np.all((clock[1:] == clock[:-1] + 1) | (clock[1:] == 0))


def test_sampling_inverts_the_cumulative_distribution() -> None:
    p = np.array([0.2, 0.5, 0.3], np.float32)
    assert [sample_category(p, u) for u in (0.0, 0.1999, 0.2001, 0.69, 0.7001, 0.9999)] == [
        0, 0, 1, 1, 2, 2]


def test_numpy_forward_equals_torchs() -> None:
    venv = DummyVecEnv(_fns(2))
    model = _model(venv)
    fast = numpy_actor_critic(model.policy)
    assert fast is not None
    rng = np.random.default_rng(0)
    obs = {"clock": rng.random((1, 1), dtype=np.float32),
           "position": rng.normal(size=(1, 2)).astype(np.float32)}
    log_probs, value = fast({k: v[0] for k, v in obs.items()})
    with torch.no_grad():
        tensor_obs = {k: torch.as_tensor(v) for k, v in obs.items()}
        dist = model.policy.get_distribution(tensor_obs)
        want = dist.distribution.logits[0].numpy()
        want_value = model.policy.predict_values(tensor_obs)[0, 0].item()
    np.testing.assert_allclose(log_probs, want, atol=1e-6)
    assert value == pytest.approx(want_value, abs=1e-6)
    # another network (SB3's own extractor) is not translated: torch is used instead
    from stable_baselines3 import PPO

    assert numpy_actor_critic(PPO("MultiInputPolicy", venv, device="cpu").policy) is None
    venv.close()


def test_async_refuses_envs_it_cannot_step_one_at_a_time() -> None:
    subproc = SubprocVecEnv(_fns(2), start_method="fork")
    try:
        with pytest.raises(ConfigError, match=r"make_vec_env.*rollout='async'"):
            single_env_stepper(subproc)
    finally:
        subproc.close()
    from stable_baselines3.common.vec_env import VecNormalize

    with pytest.raises(ConfigError, match="cannot step through VecNormalize"):
        single_env_stepper(VecNormalize(DummyVecEnv(_fns(2))))


class BanditEnv(gym.Env):
    """One-step episodes: action 2 pays 1, the others 0 (the observation is noise)."""

    observation_space = gym.spaces.Dict({"noise": gym.spaces.Box(-1, 1, (2,), np.float32)})
    action_space = gym.spaces.Discrete(3)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[Any, dict]:
        super().reset(seed=seed)
        return {"noise": self.np_random.uniform(-1, 1, 2).astype(np.float32)}, {}

    def step(self, action: int) -> tuple[Any, float, bool, bool, dict]:
        obs = {"noise": self.np_random.uniform(-1, 1, 2).astype(np.float32)}
        return obs, float(int(action) == 2), True, False, {}


@pytest.mark.parametrize("workers", [1, 2])
def test_ppo_learns_a_bandit_through_async_rollouts(workers: int) -> None:
    envs = [BanditEnv for _ in range(2)]
    venv = (DummyVecEnv(envs) if workers == 1
            else WorkerPoolVecEnv(envs, workers, start_method="fork"))
    model = AsyncRolloutPPO("MultiInputPolicy", venv, n_steps=64, batch_size=32, seed=0,
                            learning_rate=3e-3, device="cpu",
                            policy_kwargs=paper_policy_kwargs([16, 16]))
    try:
        before = _probability_of_best(model)
        model.learn(total_timesteps=1536)
        after = _probability_of_best(model)
    finally:
        venv.close()
    assert before < 0.5 < 0.95 < after


def _probability_of_best(model: AsyncRolloutPPO) -> float:
    obs = {"noise": torch.zeros((1, 2))}
    with torch.no_grad():
        return float(model.policy.get_distribution(obs).distribution.probs[0, 2])


class BrokenEnv(ClockEnv):
    """Raises on its fourth step."""

    def step(self, action: int) -> tuple[Any, float, bool, bool, dict]:
        if getattr(self, "calls", 0) >= 3:
            raise RuntimeError("broken env")
        self.calls = getattr(self, "calls", 0) + 1
        return super().step(action)


def test_a_worker_that_dies_mid_rollout_stops_collection_and_the_pool_closes() -> None:
    pool = WorkerPoolVecEnv([BrokenEnv, ClockEnv], 2, start_method="fork")
    model = _model(pool)
    _, cb = model._setup_learn(N_STEPS * 2, None)
    with pytest.raises((EOFError, ConnectionError)):
        model.collect_rollouts(model.env, cb, model.rollout_buffer, N_STEPS)
    pool.close()  # does not hang nor raise
    assert all(not p.is_alive() for p in pool.processes)

"""pulslam's PPO update equals stable-baselines3's ``PPO.train`` on the same rollout."""

from __future__ import annotations

import copy
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import PPO
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import DummyVecEnv

from pulslam.policy_net import paper_policy_kwargs
from pulslam.training.ppo_update import ppo_update


class NoiseEnv(gym.Env):
    observation_space = gym.spaces.Dict({
        "lidar": gym.spaces.Box(0, 1, (6,), np.float32),
        "coverage": gym.spaces.Box(0, 1, (1,), np.float32),
    })
    action_space = gym.spaces.Discrete(3)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[Any, dict]:
        super().reset(seed=seed)
        return self.observation_space.sample(), {}

    def step(self, action: int) -> tuple[Any, float, bool, bool, dict]:
        return self.observation_space.sample(), 0.0, False, False, {}


def _model(paper_network: bool, **kwargs: Any) -> PPO:
    venv = DummyVecEnv([NoiseEnv, NoiseEnv])
    policy_kwargs = paper_policy_kwargs([16, 16]) if paper_network else {}
    model = PPO("MultiInputPolicy", venv, n_steps=48, batch_size=20, n_epochs=3, seed=0,
                device="cpu", policy_kwargs=policy_kwargs, **kwargs)
    model.set_logger(configure(None, []))
    rng = np.random.default_rng(1)
    buffer = model.rollout_buffer
    for key in buffer.observations:
        buffer.observations[key][:] = rng.random(buffer.observations[key].shape)
    buffer.actions[:] = rng.integers(0, 3, size=buffer.actions.shape)
    buffer.log_probs[:] = np.log(rng.uniform(0.2, 0.5, size=buffer.log_probs.shape))
    buffer.values[:] = rng.normal(size=buffer.values.shape)
    buffer.returns[:] = rng.normal(size=buffer.returns.shape)
    buffer.advantages[:] = rng.normal(size=buffer.advantages.shape)
    buffer.full, buffer.pos = True, buffer.buffer_size
    if "target_kl" in kwargs:  # the policy's own log-probabilities: the KL starts at 0
        import torch

        obs = {k: torch.as_tensor(v.reshape(-1, *v.shape[2:])) for k, v in
               buffer.observations.items()}
        with torch.no_grad():
            _, log_prob, _ = model.policy.evaluate_actions(
                obs, torch.as_tensor(buffer.actions.reshape(-1)).long())
        buffer.log_probs[:] = log_prob.numpy().reshape(buffer.log_probs.shape)
    model._current_progress_remaining = 1.0
    return model


@pytest.mark.parametrize(("paper_network", "kwargs"), [
    (True, {}),
    (False, {}),  # SB3's own extractor: the generic path through evaluate_actions
    (True, {"clip_range_vf": 0.1, "ent_coef": 0.01}),
    (True, {"target_kl": 0.0005, "learning_rate": 3e-3}),  # stops early, where SB3 does
])
def test_update_equals_sb3s(paper_network: bool, kwargs: dict) -> None:
    ours, theirs = _model(paper_network, **kwargs), _model(paper_network, **kwargs)
    theirs.policy = copy.deepcopy(ours.policy)
    theirs.policy.optimizer = type(ours.policy.optimizer)(
        theirs.policy.parameters(), **ours.policy.optimizer.defaults)
    before = [p.detach().numpy().copy() for p in ours.policy.parameters()]
    np.random.seed(5)
    ppo_update(ours)
    np.random.seed(5)
    theirs.train()
    assert ours._n_updates == theirs._n_updates
    for a, b in zip(ours.policy.parameters(), theirs.policy.parameters(), strict=True):
        np.testing.assert_allclose(a.detach().numpy(), b.detach().numpy(), atol=2e-5)
    for key in ("train/policy_gradient_loss", "train/value_loss", "train/entropy_loss",
                "train/clip_fraction", "train/approx_kl", "train/loss", "train/n_updates"):
        assert ours.logger.name_to_value[key] == pytest.approx(
            theirs.logger.name_to_value[key], rel=1e-4, abs=1e-6), key
    moved = max(float(np.abs(p.detach().numpy() - b).max())
                for p, b in zip(ours.policy.parameters(), before, strict=True))
    assert moved > 1e-3  # the update did move the weights
    if "target_kl" in kwargs:
        assert ours._n_updates < 3  # stopped before its last epoch, as SB3 did

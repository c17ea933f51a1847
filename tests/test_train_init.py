"""``train.init_policy``: PPO starts from another run's weights, or refuses a misfit."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from pulslam.config import load_config
from pulslam.env import ExplorationEnv
from pulslam.errors import CheckpointError
from pulslam.policy_net import paper_policy_kwargs
from pulslam.train import load_initial_weights

FRONTIER = ["env.observation=frontier", "env.actions=extended"]


def _model(overrides: list[str], seed: int):
    from stable_baselines3 import PPO

    cfg = load_config(overrides=overrides)
    env = ExplorationEnv("env2", backend="odometry", config=cfg, seed=0)
    return PPO("MultiInputPolicy", env, policy_kwargs=paper_policy_kwargs(cfg.train.hidden),
               seed=seed, device="cpu", n_steps=64, batch_size=32)


def test_init_policy_loads_every_weight(tmp_path: Path) -> None:
    source = _model(FRONTIER, seed=1)
    source.save(tmp_path / "warm.zip")
    target = _model(FRONTIER, seed=2)
    before = {k: v.clone() for k, v in target.policy.state_dict().items()}
    load_initial_weights(target, str(tmp_path / "warm.zip"))
    after, want = target.policy.state_dict(), source.policy.state_dict()
    assert any(not torch.equal(before[k], want[k]) for k in want)  # the seeds differ
    assert all(torch.equal(after[k], want[k]) for k in want)


def test_init_policy_of_another_network_is_refused(tmp_path: Path) -> None:
    _model([], seed=1).save(tmp_path / "paper.zip")  # 3 actions, no guide input
    with pytest.raises(CheckpointError, match=r"init_policy .*paper\.zip"):
        load_initial_weights(_model(FRONTIER, seed=2), str(tmp_path / "paper.zip"))
    with pytest.raises(CheckpointError):
        load_initial_weights(_model(FRONTIER, seed=2), str(tmp_path / "missing.zip"))

"""The paper's network: shared 2×64 tanh backbone, separate policy (3) and value (1) heads."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from gymnasium import spaces
from stable_baselines3.common.policies import MultiInputActorCriticPolicy

from pulslam.errors import InvalidArgumentError
from pulslam.policy_net import SharedBackbone, observation_keys, paper_policy_kwargs


def _obs_space(n: int = 24) -> spaces.Dict:
    # Deliberately listed coverage-first: the extractor must still put the lidar first.
    return spaces.Dict(
        {
            "coverage": spaces.Box(0.0, 1.0, shape=(1,), dtype=np.float32),
            "lidar": spaces.Box(0.0, 1.0, shape=(n,), dtype=np.float32),
        }
    )


def _policy(n: int = 24) -> MultiInputActorCriticPolicy:
    return MultiInputActorCriticPolicy(
        _obs_space(n), spaces.Discrete(3), lambda _: 3e-4, **paper_policy_kwargs()
    )


def test_architecture_is_the_papers() -> None:
    policy = _policy()
    fe = policy.features_extractor
    assert isinstance(fe, SharedBackbone)
    layers = list(fe.backbone)
    assert [type(m).__name__ for m in layers] == ["Linear", "Tanh", "Linear", "Tanh"]
    assert (layers[0].in_features, layers[0].out_features) == (25, 64)  # N + 1 inputs
    assert (layers[2].in_features, layers[2].out_features) == (64, 64)
    # No per-head hidden layers: the heads sit directly on the shared 64 features.
    assert len(list(policy.mlp_extractor.policy_net)) == 0
    assert len(list(policy.mlp_extractor.value_net)) == 0
    assert (policy.action_net.in_features, policy.action_net.out_features) == (64, 3)
    assert (policy.value_net.in_features, policy.value_net.out_features) == (64, 1)
    n_params = sum(p.numel() for p in policy.parameters())
    assert n_params == (25 * 64 + 64) + (64 * 64 + 64) + (64 * 3 + 3) + (64 + 1)


def test_actor_and_critic_share_the_backbone_tensors() -> None:
    policy = _policy()
    assert policy.share_features_extractor
    assert policy.pi_features_extractor is policy.vf_features_extractor
    assert policy.pi_features_extractor is policy.features_extractor
    pi_ids = {id(p) for p in policy.pi_features_extractor.parameters()}
    vf_ids = {id(p) for p in policy.vf_features_extractor.parameters()}
    assert pi_ids == vf_ids and len(pi_ids) == 4
    # The optimiser sees every parameter exactly once (the backbone is not duplicated).
    opt_params = [p for group in policy.optimizer.param_groups for p in group["params"]]
    assert len(opt_params) == len({id(p) for p in opt_params}) == 8
    assert pi_ids <= {id(p) for p in opt_params}


def test_policy_and_value_losses_both_reach_the_backbone() -> None:
    policy = _policy()
    obs = {"lidar": torch.rand(5, 24), "coverage": torch.rand(5, 1)}
    first = policy.features_extractor.backbone[0].weight
    dist = policy.get_distribution(obs)
    dist.distribution.logits.sum().backward()
    grad_pi = first.grad.clone()
    assert grad_pi.abs().sum() > 0
    policy.zero_grad()
    policy.predict_values(obs).sum().backward()
    assert first.grad.abs().sum() > 0
    assert not torch.allclose(first.grad, grad_pi)


def test_concatenation_order_is_lidar_then_coverage() -> None:
    space = _obs_space(3)
    assert observation_keys(space) == ["lidar", "coverage"]
    fe = SharedBackbone(space, hidden=[2])
    lin = fe.backbone[0]
    with torch.no_grad():
        lin.weight.zero_()
        lin.bias.zero_()
        lin.weight[0, 3] = 1.0  # input 3 = coverage (after 3 lidar values)
        lin.weight[1, 0] = 1.0  # input 0 = first lidar beam
    out = fe({"lidar": torch.tensor([[0.5, 0.0, 0.0]]), "coverage": torch.tensor([[0.25]])})
    np.testing.assert_allclose(out.detach().numpy(), np.tanh([[0.25, 0.5]]), rtol=1e-6)


def test_bad_spaces_and_widths_are_refused() -> None:
    with pytest.raises(InvalidArgumentError, match="Dict"):
        SharedBackbone(spaces.Box(0, 1, (4,)))
    with pytest.raises(InvalidArgumentError, match="widths"):
        SharedBackbone(_obs_space(), hidden=[64, 0])

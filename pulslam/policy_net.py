"""The paper's network as a stable-baselines3 features extractor.

"Neural Networks" section of the paper: the Dict observation (``N`` normalised lidar ranges and
the 1-D coverage ratio) is concatenated into an ``N + 1`` vector, passed through a *shared*
backbone of two fully connected 64-unit layers with tanh, and fed to two separate heads: policy
logits over the three actions and a scalar value.

Stable-Baselines3 2.x no longer shares hidden layers between actor and critic through
``net_arch``. The faithful construction is a features extractor that holds the backbone, shared
by both heads (``share_features_extractor=True``), with empty per-head MLPs
(``net_arch=dict(pi=[], vf=[])``): the policy's ``action_net`` (64 → 3) and ``value_net``
(64 → 1) then sit directly on the shared 64-unit representation. :func:`paper_policy_kwargs`
returns exactly those keyword arguments for ``PPO("MultiInputPolicy", ..., policy_kwargs=...)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from pulslam.errors import InvalidArgumentError

OBSERVATION_ORDER: tuple[str, ...] = ("lidar", "coverage")
"""Concatenation order of the paper's observation ``O_t = [ŝ_t, c_t]``."""


def observation_keys(space: spaces.Dict) -> list[str]:
    """Keys of ``space`` in concatenation order: the paper's keys first, any others sorted."""
    known = [k for k in OBSERVATION_ORDER if k in space.spaces]
    rest = sorted(k for k in space.spaces if k not in OBSERVATION_ORDER)
    return known + rest


class SharedBackbone(BaseFeaturesExtractor):
    """Concatenate the Dict observation and apply the shared tanh MLP.

    Args:
        observation_space: a ``Dict`` of ``Box`` spaces (``lidar``: ``(N,)``, ``coverage``:
            ``(1,)``); each entry is flattened, then they are concatenated in
            :func:`observation_keys` order into a ``(batch, N + 1)`` tensor.
        hidden: widths of the fully connected layers, each followed by tanh; the paper's
            ``[64, 64]``. ``features_dim`` is the last width.
    """

    def __init__(self, observation_space: gym.Space, hidden: Sequence[int] = (64, 64)) -> None:
        if not isinstance(observation_space, spaces.Dict):
            raise InvalidArgumentError(
                f"SharedBackbone needs a Dict observation space, got {observation_space}"
            )
        widths = [int(w) for w in hidden]
        if not widths or any(w < 1 for w in widths):
            raise InvalidArgumentError(f"hidden layer widths must be ≥ 1 and non-empty: {hidden}")
        super().__init__(observation_space, features_dim=widths[-1])
        self.keys = observation_keys(observation_space)
        in_dim = 0
        for key in self.keys:
            sub = observation_space.spaces[key]
            if not isinstance(sub, spaces.Box):
                raise InvalidArgumentError(f"observation {key!r} must be a Box, got {sub}")
            in_dim += int(np.prod(sub.shape))
        self.input_dim = in_dim
        layers: list[nn.Module] = []
        previous = in_dim
        for width in widths:
            layers += [nn.Linear(previous, width), nn.Tanh()]
            previous = width
        self.backbone = nn.Sequential(*layers)

    def forward(self, observations: dict[str, torch.Tensor]) -> torch.Tensor:  # type: ignore[override]
        """``(batch, N + 1)`` concatenated observation → ``(batch, hidden[-1])`` features."""
        flat = [torch.flatten(observations[key], start_dim=1) for key in self.keys]
        return self.backbone(torch.cat(flat, dim=1))


def paper_policy_kwargs(hidden: Sequence[int] = (64, 64)) -> dict[str, Any]:
    """``policy_kwargs`` of the paper's network for SB3's ``MultiInputPolicy``.

    One :class:`SharedBackbone` shared by actor and critic, no per-head hidden layers: the
    policy head is ``Linear(hidden[-1], 3)`` and the value head ``Linear(hidden[-1], 1)``.
    """
    return {
        "features_extractor_class": SharedBackbone,
        "features_extractor_kwargs": {"hidden": [int(w) for w in hidden]},
        "share_features_extractor": True,
        "net_arch": {"pi": [], "vf": []},
    }


def adam_kwargs() -> dict[str, Any]:
    """Adam's keyword arguments: the fused CPU kernel where PyTorch has one (>= 2.4).

    One kernel call per step instead of a dozen small tensor ops per parameter: the PPO
    update of the 64×64 network takes about a fifth less time (same algorithm, the sums
    are only ordered differently).
    """
    major, minor = (int(part) for part in torch.__version__.split(".")[:2])
    return {"fused": True} if (major, minor) >= (2, 4) else {}

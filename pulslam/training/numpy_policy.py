"""The policy network's forward pass for one observation, in NumPy.

During a rollout the policy is fixed, and the per-env (``async``) collection asks it for one
observation at a time, in the env workers or in the main process. Through torch every such
call costs about half a millisecond of module and tensor overhead, which on a 2-core machine is
taken from the env steps; the same tanh MLP in NumPy costs a few tens of microseconds. The
weights are copied once per rollout, as plain arrays that can be sent to a worker.

Only the paper's network (:class:`~pulslam.policy_net.SharedBackbone` + linear/tanh/ReLU
heads over Box observations) is translated; :func:`numpy_actor_critic` returns ``None`` for
anything else, and the caller uses torch. Float32 throughout, as torch; the outputs agree
with torch's to rounding (``tests/test_async_rollout.py``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from torch import nn

from pulslam.policy_net import SharedBackbone

Layer = tuple[str, np.ndarray, np.ndarray] | tuple[str]
"""``("linear", weightᵀ, bias)``, ``("tanh",)`` or ``("relu",)``: plain data, so the network
can be sent to a worker process (``pickle``) and run there."""


def _layers(modules: Sequence[nn.Module]) -> list[Layer] | None:
    """NumPy versions of a sequence of Linear / Tanh / ReLU modules, or None."""
    out: list[Layer] = []
    for module in modules:
        if isinstance(module, nn.Linear):
            weight = module.weight.detach().cpu().numpy().astype(np.float32).T.copy()
            bias = (module.bias.detach().cpu().numpy().astype(np.float32)
                    if module.bias is not None else np.zeros(weight.shape[1], np.float32))
            out.append(("linear", weight, bias))
        elif isinstance(module, nn.Tanh):
            out.append(("tanh",))
        elif isinstance(module, nn.ReLU):
            out.append(("relu",))
        elif isinstance(module, nn.Identity):
            continue
        else:
            return None
    return out


def _run(layers: list[Layer], x: np.ndarray) -> np.ndarray:
    for layer in layers:
        if layer[0] == "linear":
            x = x @ layer[1] + layer[2]  # type: ignore[misc]
        elif layer[0] == "tanh":
            x = np.tanh(x)
        else:
            x = np.maximum(x, np.float32(0))
    return x


def sample_category(probabilities: np.ndarray, uniform: float) -> int:
    """Inverse-CDF draw from a categorical distribution with one uniform number in [0, 1):
    the first category whose running sum (in float64, left to right) exceeds
    ``uniform × total``."""
    values = probabilities.tolist()
    threshold = uniform * sum(values)
    running = 0.0
    for category, value in enumerate(values):
        running += value
        if running > threshold:
            return category
    return len(values) - 1


def env_stream(seed: int | None, first_timestep: int, index: int) -> np.random.Generator:
    """Env ``index``'s action-sampling stream for the rollout that starts at ``first_timestep``."""
    return np.random.default_rng([0 if seed is None else int(seed), int(first_timestep),
                                  int(index)])


class NumpyActorCritic:
    """Log-probabilities of the actions and the value of one observation."""

    def __init__(self, keys: list[str], trunk: list[Layer], actor: list[Layer],
                 critic: list[Layer]) -> None:
        self.keys = keys
        self.trunk, self.actor, self.critic = trunk, actor, critic

    def __call__(self, obs: dict[str, np.ndarray]) -> tuple[np.ndarray, float]:
        """``(log-probabilities (n_actions,), value)`` of one Dict observation."""
        x = np.concatenate([np.asarray(obs[k], np.float32).ravel() for k in self.keys])
        features = _run(self.trunk, x)
        logits = _run(self.actor, features)
        top = logits.max()
        log_probs = logits - (top + np.log(np.exp(logits - top).sum()))
        return log_probs, float(_run(self.critic, features)[0])


def numpy_actor_critic(policy: Any) -> NumpyActorCritic | None:
    """The NumPy forward pass of an SB3 ``MultiInputActorCriticPolicy`` built on the paper's
    shared backbone with a discrete action head, or ``None`` if it is another network."""
    extractor = getattr(policy, "features_extractor", None)
    space = getattr(policy, "observation_space", None)
    if not (isinstance(extractor, SharedBackbone) and policy.share_features_extractor
            and isinstance(space, spaces.Dict)
            and all(isinstance(s, spaces.Box) for s in space.spaces.values())
            and isinstance(policy.action_space, spaces.Discrete)):
        return None
    mlp = policy.mlp_extractor
    trunk = _layers(list(extractor.backbone))
    actor = _layers([*mlp.policy_net, policy.action_net])
    critic = _layers([*mlp.value_net, policy.value_net])
    if trunk is None or actor is None or critic is None:
        return None
    return NumpyActorCritic(list(extractor.keys), trunk, actor, critic)


def act(policy: NumpyActorCritic, obs: dict[str, np.ndarray],
        stream: np.random.Generator) -> tuple[int, float, float]:
    """``(action, value, log-probability)`` for one observation, the action drawn from the
    env's ``stream``: the one rule by which both the workers and the main process act."""
    log_probs, value = policy(obs)
    action = sample_category(np.exp(log_probs), float(stream.random()))
    return action, value, float(log_probs[action])

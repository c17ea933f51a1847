"""Behaviour-cloning warm start: the teacher's action mapping and the cloning itself."""

from __future__ import annotations

import numpy as np
import pytest

from pulslam.agent import action_commands
from pulslam.config import load_config
from pulslam.training.pretrain import Demonstrations, behaviour_clone, nearest_action

EXTENDED = action_commands(load_config(overrides=["env.actions=extended"]))
PAPER = action_commands(load_config())


@pytest.mark.parametrize(("command", "actions", "expected"), [
    ((0.2, 0.0), EXTENDED, 0),     # straight on
    ((0.2, 0.35), EXTENDED, 1),    # an arc to the left
    ((0.18, -0.5), EXTENDED, 2),   # an arc to the right
    ((0.0, 1.0), EXTENDED, 3),     # the pure-pursuit in-place turn, left
    ((0.02, -0.6), EXTENDED, 4),   # nearly stopped, turning right
    ((0.0, 0.0), EXTENDED, 3),     # a stop (scan veto): turn in place
    (None, EXTENDED, 3),           # the teacher has finished
    ((0.0, 1.0), PAPER, 1),        # no in-place turns: the nearest arc
    ((0.2, -0.1), PAPER, 0),
])
def test_nearest_action(command, actions, expected) -> None:
    assert nearest_action(command, actions) == expected


def test_cloning_fits_a_separable_teacher() -> None:
    from gymnasium import spaces
    from stable_baselines3.common.policies import MultiInputActorCriticPolicy

    from pulslam.policy_net import paper_policy_kwargs

    space = spaces.Dict({"a": spaces.Box(-1, 1, (2,), np.float32)})
    policy = MultiInputActorCriticPolicy(space, spaces.Discrete(3), lambda _: 0.0,
                                         **paper_policy_kwargs([16]))
    rng = np.random.default_rng(0)
    x = rng.uniform(-1, 1, (600, 2)).astype(np.float32)
    y = np.where(x[:, 0] > 0.3, 0, np.where(x[:, 0] < -0.3, 2, 1))  # teacher: by x[0]
    losses = behaviour_clone(policy, Demonstrations({"a": x}, y, 1, 0), epochs=40,
                             batch_size=64, learning_rate=3e-3, seed=0)
    assert losses[-1] < 0.5 * losses[0]
    pred, _ = policy.predict({"a": x}, deterministic=True)
    assert np.mean(pred == y) > 0.9

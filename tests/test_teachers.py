"""Teachers of the warm start: the guide follower's rule by hand, DAgger's labels."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pulslam.agent import action_commands
from pulslam.config import load_config
from pulslam.env import ExplorationEnv
from pulslam.errors import ConfigError, InvalidArgumentError
from pulslam.training.pretrain import (
    Demonstrations,
    collect_demonstrations,
    merge_demonstrations,
)
from pulslam.training.teachers import GuideFollower, make_teacher

FRONTIER = ["env.observation=frontier", "env.actions=extended", "lsd.reference=frontier",
            "lsd.lidar_detector=false", "env.shield=true"]
EXTENDED = action_commands(load_config(overrides=["env.actions=extended"]))
PAPER = action_commands(load_config())


def _guide(bearing: float | None, distance: float = 0.5) -> dict[str, np.ndarray]:
    if bearing is None:
        return {"guide": np.array([0.0, 0.0, 1.0, 1.0], dtype=np.float32)}
    return {"guide": np.array([math.cos(bearing), math.sin(bearing), distance, 0.0],
                              dtype=np.float32)}


@pytest.mark.parametrize(("bearing", "extended", "paper"), [
    (0.0, 0, 0),            # on the path: forward
    (0.1, 0, 0),            # within the arc threshold (0.15 rad)
    (0.3, 1, 1),            # a little to the left: arc left
    (-0.3, 2, 2),           # a little to the right: arc right
    (1.0, 3, 1),            # far to the left: turn in place (paper: arc)
    (-2.5, 4, 2),           # behind, on the right: turn in place right
    (math.pi, 3, 1),        # straight behind (sin = +0): left
    (None, 3, 1),           # no goal known: look around to the left
])
def test_the_guide_follower_rule_by_hand(bearing, extended, paper) -> None:
    assert GuideFollower(EXTENDED)(_guide(bearing)) == extended
    assert GuideFollower(PAPER)(_guide(bearing)) == paper


def test_the_guide_follower_refuses_what_it_cannot_follow() -> None:
    with pytest.raises(InvalidArgumentError, match="guide"):
        GuideFollower(EXTENDED)({"lidar": np.zeros(24, np.float32)})
    with pytest.raises(InvalidArgumentError, match="arc_threshold"):
        GuideFollower(EXTENDED, spin_threshold=0.1, arc_threshold=0.2)
    with pytest.raises(InvalidArgumentError, match="observation = 'frontier'"):
        make_teacher("guide", load_config(), PAPER)
    with pytest.raises(ConfigError, match="pretrain_teacher"):
        load_config(overrides=["train.pretrain_teacher=oracle"])


class _AlwaysForward:
    """A stand-in driver (an SB3 policy's ``predict``) that always drives straight on."""

    def predict(self, observation, deterministic=True):
        return np.array(0), None


def _env() -> ExplorationEnv:
    cfg = load_config(overrides=[*FRONTIER, "env.max_episode_steps=60"])
    return ExplorationEnv("env2", backend="odometry", config=cfg, seed=0)


def test_dagger_labels_are_the_teachers_action_in_the_drivers_states() -> None:
    env = _env()
    teacher = make_teacher("guide", env.config, env.agent.commands)
    demos = collect_demonstrations(env, 150, 0, env.config, teacher, driver=_AlwaysForward())
    rows = [{k: v[i] for k, v in demos.observations.items()} for i in range(150)]
    labels = np.array([teacher(o) for o in rows])
    assert np.array_equal(demos.actions, labels)
    assert demos.agreement == pytest.approx(float(np.mean(labels == 0)))
    assert demos.episodes >= 2  # 60-step episodes, every step kept
    assert demos.returns is not None and demos.returns.shape == (150,)


def test_teacher_demonstrations_are_seeded() -> None:
    a = collect_demonstrations(_env(), 80, 3, _env().config)
    b = collect_demonstrations(_env(), 80, 3, _env().config)
    assert np.array_equal(a.actions, b.actions)
    assert np.array_equal(a.observations["guide"], b.observations["guide"])
    assert a.agreement is None


def test_merging_demonstrations_concatenates_every_array() -> None:
    a = Demonstrations({"x": np.zeros((2, 3))}, np.array([0, 1]), 1, 0, np.array([1.0, 2.0]))
    b = Demonstrations({"x": np.ones((1, 3))}, np.array([4]), 2, 1, np.array([3.0]))
    m = merge_demonstrations(a, b)
    assert m.observations["x"].shape == (3, 3) and m.observations["x"][2, 0] == 1.0
    assert m.actions.tolist() == [0, 1, 4] and m.returns.tolist() == [1.0, 2.0, 3.0]
    assert (m.episodes, m.collisions) == (3, 1)

"""Gymnasium registration of ``pulslam/Explore-v0``, cheap enough to run on ``import pulslam``.

The id points at ``pulslam.env:ExplorationEnv`` by string, so registering imports neither the
environment nor the SLAM stack; ``gymnasium.make`` imports them when it builds the env.
"""

from __future__ import annotations

ENV_ID = "pulslam/Explore-v0"
"""Gymnasium id of :class:`pulslam.env.ExplorationEnv`."""

ENV_ENTRY_POINT = "pulslam.env:ExplorationEnv"

MAX_EPISODE_STEPS = 5000
"""The registered ``TimeLimit``: Table 1's maximum of 5,000 steps per episode (also the
default of ``env.max_episode_steps``)."""


def register() -> None:
    """Register :data:`ENV_ID` with gymnasium unless it already is (safe to call repeatedly)."""
    import gymnasium as gym

    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point=ENV_ENTRY_POINT, max_episode_steps=MAX_EPISODE_STEPS)

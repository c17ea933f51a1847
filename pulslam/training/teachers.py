"""Teachers for the behaviour-cloning warm start (:mod:`pulslam.training.pretrain`).

A teacher says which discrete action it would take in the env's current state. Two kinds
(``train.pretrain_teacher``):

- ``"frontier"``: the frontier explorer drives with its own goal choice and path follower;
  its ``(v, ω)`` command is mapped to the nearest discrete action
  (:func:`nearest_action`). It knows more than the agent's observation says (its own goal,
  its path, the full scan), so a cloned policy sees states it cannot tell apart and
  imitates an average of the teacher's choices.
- ``"guide"``: :class:`GuideFollower`, a fixed rule on the agent's **own observation**
  (the frontier guide's bearing, ``env.observation = "frontier"``): turn in place towards
  the guide's path point when it lies far to the side, arc towards it when it lies a little
  to the side, else drive on. Because it reads only the observation, a policy can imitate
  it exactly, and DAgger (``train.dagger_rounds``) can label any state the policy visits.
  Obstacles are left to the agent's safety shield (``env.shield``), as at test time.

Both see the same SLAM estimate as the agent, never the ground truth.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pulslam.errors import InvalidArgumentError

TEACHERS = ("frontier", "guide")
"""Names of ``train.pretrain_teacher``."""


def nearest_action(command: tuple[float, float] | None,
                   actions: tuple[tuple[float, float], ...]) -> int:
    """The discrete action closest to a continuous ``(v, ω)`` command.

    Distance in time-normalised units: ``v`` over the fastest action's speed and ``ω`` over
    the fastest turn. ``None`` (the teacher has finished) maps to the first in-place turn if
    there is one, else to the first turning action.
    """
    v_scale = max(abs(a[0]) for a in actions) or 1.0
    w_scale = max(abs(a[1]) for a in actions) or 1.0
    if command is None:
        spins = [i for i, a in enumerate(actions) if a[0] == 0.0 and a[1] > 0]
        return spins[0] if spins else 1
    v, w = command
    spins = [i for i, a in enumerate(actions) if a[0] == 0.0]
    if abs(v) < 0.25 * v_scale and spins:  # a stop or an in-place turn: turn in place
        return max(spins, key=lambda i: actions[i][1] * (1.0 if w >= 0 else -1.0))
    best, best_d = 0, math.inf
    for i, (av, aw) in enumerate(actions):
        d = ((v - av) / v_scale) ** 2 + ((w - aw) / w_scale) ** 2
        if d < best_d - 1e-12:
            best, best_d = i, d
    return best


class GuideFollower:
    """Follow the frontier guide's bearing, from the observation alone.

    Per step, with ``β`` the bearing of the guide's path point (``atan2`` of the guide
    observation's sine and cosine):

    - no goal known: the left in-place turn (look around);
    - ``|β| > spin_threshold``: the in-place turn towards it;
    - ``|β| > arc_threshold``: the arc towards it;
    - else forward.

    With the paper's three actions (no in-place turns) the arcs stand in for the turns.

    Args:
        actions: ``(v, ω)`` of each discrete action (:func:`pulslam.agent.action_commands`).
        spin_threshold: rad beyond which the robot turns in place (0.5 rad ≈ 29°: the arcs'
            0.5 m radius would swing the robot wide of a path point 0.35 m ahead).
        arc_threshold: rad beyond which it arcs (0.15 rad ≈ 9°, about one step's turn).
    """

    def __init__(self, actions: tuple[tuple[float, float], ...],
                 spin_threshold: float = 0.5, arc_threshold: float = 0.15) -> None:
        if not 0 <= arc_threshold <= spin_threshold <= math.pi:
            raise InvalidArgumentError(
                "the guide follower needs 0 ≤ arc_threshold ≤ spin_threshold ≤ π, got "
                f"{arc_threshold!r} and {spin_threshold!r}")
        self.spin_threshold = float(spin_threshold)
        self.arc_threshold = float(arc_threshold)
        self._forward = _pick(actions, lambda v, w: v > 0 and w == 0.0, "drives straight on")
        self._arc_left = _pick(actions, lambda v, w: v > 0 and w > 0, "arcs left")
        self._arc_right = _pick(actions, lambda v, w: v > 0 and w < 0, "arcs right")
        spin_left = [i for i, (v, w) in enumerate(actions) if v == 0.0 and w > 0]
        spin_right = [i for i, (v, w) in enumerate(actions) if v == 0.0 and w < 0]
        self._spin_left = spin_left[0] if spin_left else self._arc_left
        self._spin_right = spin_right[0] if spin_right else self._arc_right

    def reset(self, env: Any) -> None:
        """Nothing to forget: the rule has no state."""

    def act(self, env: Any, observation: dict[str, np.ndarray]) -> int:
        """The rule's action for ``observation`` (``env`` is not read)."""
        return self(observation)

    def __call__(self, observation: dict[str, np.ndarray]) -> int:
        if "guide" not in observation:
            raise InvalidArgumentError(
                "the guide teacher needs env.observation = 'frontier' (the observation has "
                f"no 'guide' entry, only {sorted(observation)})")
        guide = observation["guide"]
        if float(guide[3]) > 0.5:  # no goal known
            return self._spin_left
        bearing = math.atan2(float(guide[1]), float(guide[0]))
        if abs(bearing) > self.spin_threshold:
            return self._spin_left if bearing > 0 else self._spin_right
        if bearing > self.arc_threshold:
            return self._arc_left
        if bearing < -self.arc_threshold:
            return self._arc_right
        return self._forward


class FrontierTeacher:
    """The frontier explorer's own command, mapped to the nearest discrete action."""

    def __init__(self, explore_config: Any, actions: tuple[tuple[float, float], ...]) -> None:
        from pulslam.explore.frontier import FrontierExplorer

        self._explorer = FrontierExplorer.from_config(explore_config)
        self._actions = actions

    def reset(self, env: Any) -> None:
        """Start a new episode on ``env``'s (already reset) run."""
        self._explorer.reset(env.run)

    def act(self, env: Any, observation: dict[str, np.ndarray]) -> int:
        """The explorer's command for ``env``'s run, as a discrete action."""
        return nearest_action(self._explorer.command(env.run), self._actions)


def _pick(actions: tuple[tuple[float, float], ...], test: Any, what: str) -> int:
    for i, (v, w) in enumerate(actions):
        if test(v, w):
            return i
    raise InvalidArgumentError(f"the guide follower needs an action that {what}")


def make_teacher(name: str, config: Any, actions: tuple[tuple[float, float], ...]) -> Any:
    """The teacher ``name`` (one of :data:`TEACHERS`) for an agent with ``actions``."""
    if name == "guide":
        if config.env.observation != "frontier":
            raise InvalidArgumentError(
                "train.pretrain_teacher = 'guide' needs env.observation = 'frontier', got "
                f"{config.env.observation!r}")
        return GuideFollower(actions)
    if name == "frontier":
        return FrontierTeacher(config.explore, actions)
    raise InvalidArgumentError(
        f"train.pretrain_teacher must be one of {', '.join(TEACHERS)}, got {name!r}")

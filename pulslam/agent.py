"""One agent step: everything between a SLAM estimate and an action, and back.

:class:`Agent` owns the observation (the paper's ``[ŝ_t, c_t]`` or a map-aware kind), the
mapping of a discrete action to ``(v, ω)``, the reward terms (PUR / DA-SLAM, eq. 1–2) and
LSD (eq. 6–12). :class:`pulslam.env.ExplorationEnv` wraps it for gymnasium and
:class:`pulslam.explore.policy.PolicyExplorer` calls it to evaluate a trained policy; neither
re-implements any of it, so a policy is scored the same way wherever it runs.

One step, in order (:meth:`Agent.step`):

1. ``ŝ_t`` from the step's scan; the frontier guide advances when the observation or LSD
   needs it (:mod:`pulslam.guide`);
2. LSD (when enabled): ``"lidar_static"`` (eq. 6–10) or ``"map_stagnation"`` (eq. 11–12);
   with ``lsd.reference = "frontier"`` map stagnation is vetoed while the robot makes
   progress towards the nearest reachable frontier, and ``"explored"`` ends the episode
   when none is left;
3. ``"collision"`` (the simulator's contact, or the footprint within
   ``env.collision_clearance`` of an obstacle) overrides any LSD reason;
4. ``"success"`` when ``success_coverage`` is set and reached (off by default);
5. the reward of the step, with eq. 1's −100 branch for the reasons in
   ``reward.penalised_terminations``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces

from pulslam.config import PulslamConfig
from pulslam.errors import InvalidArgumentError
from pulslam.observation import BeamSampler, check_n_beams, check_sampling, coverage_observation
from pulslam.reward import RewardTerms, check_reward_kind, reward_from_config
from pulslam.stagnation import LSD, MAP_STAGNATION, window_seconds

COLLISION = "collision"
"""Termination reason of a collision (the −100 branch of eq. 1)."""
SUCCESS = "success"
"""Termination reason when ``success_coverage`` is reached (no penalty)."""
EXPLORED = "explored"
"""Termination reason when no reachable frontier is left (``lsd.reference = "frontier"``)."""

ACTION_SETS: dict[str, tuple[str, ...]] = {
    "paper": ("forward", "left", "right"),
    "extended": ("forward", "left", "right", "spin_left", "spin_right"),
}
"""Action names of each ``env.actions`` set, in action-index order."""

GUIDE_FEATURES = 4
"""Length of the ``guide`` observation: cos and sin of the bearing, scaled path distance,
and a flag that no goal is known."""


def action_names(config: PulslamConfig) -> tuple[str, ...]:
    """Names of the discrete actions of ``config.env.actions``."""
    return ACTION_SETS[config.env.actions]


def action_commands(config: PulslamConfig) -> tuple[tuple[float, float], ...]:
    """``(v, ω)`` of each action: forward / arcs at ``forward_speed`` and ``±turn_rate``
    (Table 1), then (``extended``) in-place turns at ``±spin_rate``."""
    env = config.env
    v, w = float(env.forward_speed), float(env.turn_rate)
    commands: list[tuple[float, float]] = [(v, 0.0), (v, w), (v, -w)]
    if env.actions == "extended":
        commands += [(0.0, float(env.spin_rate)), (0.0, -float(env.spin_rate))]
    return tuple(commands)


def observation_space(config: PulslamConfig, n_beams: int | None = None) -> spaces.Dict:
    """The gymnasium observation space of ``config.env.observation``."""
    n = int(config.env.n_beams if n_beams is None else n_beams)
    entries: dict[str, spaces.Box] = {
        "lidar": spaces.Box(0.0, 1.0, shape=(n,), dtype=np.float32),
        "coverage": spaces.Box(0.0, 1.0, shape=(1,), dtype=np.float32),
    }
    if config.env.observation == "frontier":
        entries["guide"] = spaces.Box(-1.0, 1.0, shape=(GUIDE_FEATURES,), dtype=np.float32)
    return spaces.Dict(entries)


def uses_guide(config: PulslamConfig, lsd_enabled: bool) -> bool:
    """Whether the agent needs the frontier guide (observation or LSD reference)."""
    return config.env.observation == "frontier" or (
        lsd_enabled and config.lsd.reference == "frontier"
    )


@dataclass(frozen=True)
class AgentOutcome:
    """What one agent step (or the reset) produced.

    Attributes:
        observation: the policy's input for the next action.
        reason: the termination reason, ``None`` while the episode runs.
        terms: the step's reward terms (``None`` for the reset).
        info: per-step diagnostics (LSD state, guide state, reward terms).
    """

    observation: dict[str, np.ndarray]
    reason: str | None
    terms: RewardTerms | None
    info: dict[str, Any]


class _FrontierProgress:
    """Whether the path to the guide's frontier shrank, or the goal or route changed, within
    ``T``.

    A replan that makes the path to the same goal longer by more than ``distance`` (the map
    showed the old route blocked) starts a new route, like a new goal: the metres driven
    along the old one must not count against the new one.
    """

    def __init__(self, window: float, distance: float, route_changes: bool = True) -> None:
        self.window = float(window)
        self.distance = float(distance)
        self.route_changes = bool(route_changes)
        self._log: deque[tuple[float, tuple[int, int], float, bool]] = deque()
        self._route = 0
        self._last: tuple[int, float] | None = None

    def reset(self) -> None:
        self._log.clear()
        self._route = 0
        self._last = None

    def update(self, time: float, goal_id: int, path_distance: float, has_goal: bool) -> bool:
        if (self.route_changes and has_goal and self._last is not None
                and self._last[0] == goal_id and path_distance > self._last[1] + self.distance):
            self._route += 1
        self._last = (goal_id, path_distance) if has_goal else None
        key = (goal_id, self._route)
        self._log.append((time, key, path_distance, has_goal))
        while self._log and self._log[0][0] < time - self.window - 1e-9:
            self._log.popleft()
        if not has_goal:
            return False
        first = self._log[0]
        if any(k != key or not h for _, k, _, h in self._log):
            return True  # a new goal or route was chosen within the window
        return first[2] - path_distance >= self.distance


class Agent:
    """Observation, action → command, reward and LSD for one episode at a time.

    Args:
        config: the root configuration (``env``, ``reward``, ``lsd``, ``explore`` sections).
        world: the world of the episode (LSD's ``ε`` uses its ``A_env`` and ``T_max``; the
            ``"free"`` coverage ratio and the collision clearance use its ground truth).
        dt: the control period, s.
        reward_kind: ``"pur"`` | ``"dasl"``; ``None`` = ``config.reward.kind``.
        lsd_enabled: LSD ends episodes; ``None`` = ``config.lsd.enabled``.
        n_beams, beam_sampling: the lidar observation; ``None`` = the config's.
        success_coverage: ``c_t`` that ends an episode successfully; ``None`` =
            ``config.env.success_coverage`` (off by default).
    """

    def __init__(
        self,
        config: PulslamConfig,
        world: Any,
        dt: float,
        reward_kind: str | None = None,
        lsd_enabled: bool | None = None,
        n_beams: int | None = None,
        beam_sampling: str | None = None,
        success_coverage: float | None = None,
    ) -> None:
        cfg = config
        self.config = cfg
        self.dt = float(dt)
        self.reward_kind = check_reward_kind(
            cfg.reward.kind if reward_kind is None else reward_kind
        )
        self.lsd_enabled = bool(cfg.lsd.enabled if lsd_enabled is None else lsd_enabled)
        lidar_cfg = cfg.sim.lidar
        self.n_beams = check_n_beams(cfg.env.n_beams if n_beams is None else n_beams,
                                     lidar_cfg.n_beams)
        self.beam_sampling = check_sampling(
            cfg.env.beam_sampling if beam_sampling is None else beam_sampling
        )
        cov = cfg.env.success_coverage if success_coverage is None else success_coverage
        if cov is not None and not (isinstance(cov, int | float) and 0 < cov <= 1):
            raise InvalidArgumentError(
                f"success_coverage must be in (0, 1] or None, got {success_coverage!r}"
            )
        self.success_coverage = None if cov is None else float(cov)
        self.commands = action_commands(cfg)
        self.action_names = action_names(cfg)
        self.action_space = spaces.Discrete(len(self.commands))
        self.observation_space = observation_space(cfg, self.n_beams)
        self._sampler = BeamSampler(lidar_cfg.n_beams, self.n_beams, self.beam_sampling,
                                    lidar_cfg.range_max)
        self._full_sampler = (
            BeamSampler(lidar_cfg.n_beams, lidar_cfg.n_beams, "uniform", lidar_cfg.range_max)
            if cfg.lsd.scan == "full" else None
        )
        self._penalised = frozenset(cfg.reward.penalised_terminations)
        self._clearance = float(cfg.env.collision_clearance)
        self._footprint = float(cfg.sim.robot.radius)
        self._lidar_detector = bool(cfg.lsd.lidar_detector)
        self._frontier_obs = cfg.env.observation == "frontier"
        self._frontier_lsd = self.lsd_enabled and cfg.lsd.reference == "frontier"
        self.guide = None
        if uses_guide(cfg, self.lsd_enabled):
            from pulslam.guide import FrontierGuide

            self.guide = FrontierGuide(cfg.explore, cfg.env.guide_lookahead)
        self._progress = _FrontierProgress(window_seconds(cfg.lsd, self.dt),
                                           cfg.lsd.progress_distance,
                                           cfg.lsd.progress_route_changes)
        self.world = world
        self.lsd = LSD.from_config(cfg.lsd, world, self.dt)
        self._shield = bool(cfg.env.shield)
        if self._shield and cfg.env.actions != "extended":
            raise InvalidArgumentError(
                "env.shield needs env.actions = 'extended' (it turns in place; the paper's "
                "three actions cannot)")
        self._shield_margin = float(cfg.env.shield_margin)
        self._horizon = float(cfg.env.shield_horizon)
        self._spin = float(cfg.env.spin_rate)
        self._sticky = bool(cfg.env.shield_sticky)
        self._intent = bool(cfg.env.shield_intent)
        self._receding = bool(cfg.env.shield_receding)
        self._shield_tolerance = float(cfg.env.shield_tolerance)
        self._shield_turn: float | None = None  # ω of the current run of refusals
        self._refused: int | None = None  # the action that chose it
        self._scan: Any = None
        self.shielded = False

    # ------------------------------------------------------------------------ episode
    def set_world(self, world: Any) -> None:
        """Use ``world`` from the next :meth:`reset` on (a new ``ε`` for LSD)."""
        self.world = world
        self.lsd = LSD.from_config(self.config.lsd, world, self.dt)

    def reset(self, run: Any) -> AgentOutcome:
        """Start an episode on ``run`` (already reset): fresh LSD, guide and observation."""
        report = run.last
        self.lsd.reset()
        self._progress.reset()
        self._remember_scan(report.scan)
        self.shielded = False
        self._shield_turn = None
        self._refused = None
        lidar = self._sampler(report.scan.ranges)
        if self.lsd_enabled and self._lidar_detector:  # the first frame primes it (I = 0)
            self.lsd.lidar.update(self._lsd_vector(report, lidar))
        if self.guide is not None:
            self.guide.reset(run)
        return AgentOutcome(self._observation(run, lidar), None, None, self._info(report))

    def command(self, action: Any) -> tuple[float, float]:
        """``(v, ω)`` of a discrete action (after the safety shield, when on); refuses
        anything but a valid action index."""
        if type(action) is int or isinstance(action, np.integer):  # fast path
            ok = 0 <= action < len(self.commands)
        else:
            try:
                ok = self.action_space.contains(action)
            except (TypeError, ValueError):
                ok = False
        if not ok:
            names = ", ".join(f"{i} ({n})" for i, n in enumerate(self.action_names))
            raise InvalidArgumentError(f"action must be one of {names}, got {action!r}")
        v, w = self.commands[int(action)]
        self.shielded = False
        if self._shield and v > 0 and self._unsafe(v, w):
            self.shielded = True
            a = int(action)
            if (self._shield_turn is None or not self._sticky
                    or (self._intent and a != self._refused)):
                self._shield_turn = self._refusal_turn(w)
                self._refused = a
            return (0.0, self._shield_turn)
        self._shield_turn = None  # a refusal run ended: the next one chooses again
        self._refused = None
        return v, w

    def _unsafe(self, v: float, w: float) -> bool:
        """Whether driving ``(v, ω)`` for the shield's horizon (checked at its half and end)
        brings the footprint within the margin of a return of the latest scan.

        With ``shield_receding`` a motion inside the margin that does not bring the footprint
        closer to the returns than it is now (by more than ``shield_tolerance``) is allowed
        down to the floor ``footprint + collision_clearance + shield_tolerance``: along a wall
        or away from it, a robot already within the margin could otherwise only turn in place.
        """
        pts = self._scan_points()
        if pts.size == 0:
            return False
        nearest = math.inf
        for t in (0.5 * self._horizon, self._horizon):
            if abs(w) < 1e-9:
                px, py = v * t, 0.0
            else:
                px, py = v / w * math.sin(w * t), v / w * (1.0 - math.cos(w * t))
            nearest = min(nearest, float(np.min((pts[:, 0] - px) ** 2 + (pts[:, 1] - py) ** 2)))
        if nearest >= (self._footprint + self._shield_margin) ** 2:
            return False
        if not self._receding:
            return True
        tol = self._shield_tolerance
        if nearest < (self._footprint + self._clearance + tol) ** 2:
            return True
        now = math.sqrt(float(np.min(pts[:, 0] ** 2 + pts[:, 1] ** 2)))
        return math.sqrt(nearest) < now - tol

    def _refusal_turn(self, w: float) -> float:
        """``ω`` of the in-place turn that replaces a refused ``(v, w)``: an arc's own way
        with ``shield_intent``, else towards the guide's path (or the more open side)."""
        if self._intent and abs(w) > 1e-9:
            return math.copysign(self._spin, w)
        return self._spin if self._turn_left() else -self._spin

    def _turn_left(self) -> bool:
        """Where the shield turns: towards the guide's path when there is one (it keeps the
        inflation radius from mapped obstacles), else towards the more open side."""
        if self.guide is not None and self.guide.state.has_goal:
            return self.guide.state.bearing >= 0.0
        return self._left_is_open()

    def _left_is_open(self) -> bool:
        scan = self._scan
        r = np.minimum(np.nan_to_num(np.asarray(scan.ranges, dtype=np.float64),
                                     nan=float(scan.range_min), posinf=float(scan.range_max),
                                     neginf=float(scan.range_max)),
                       float(scan.range_max))
        left = np.sin(np.asarray(scan.angles, dtype=np.float64)) > 0
        return float(r[left].sum()) >= float(r[~left].sum())

    def _scan_points(self) -> np.ndarray:
        """``(M, 2)`` robot-frame returns of the latest scan; NaN (closer than range_min,
        touching) counts as an obstacle at range_min, inf (nothing in range) is dropped."""
        scan = self._scan
        if scan is None:
            return np.zeros((0, 2))
        ranges = np.asarray(scan.ranges, dtype=np.float64)
        angles = np.asarray(scan.angles, dtype=np.float64)
        r = np.where(np.isnan(ranges), float(scan.range_min), ranges)
        ok = np.isfinite(r)
        return np.column_stack((r[ok] * np.cos(angles[ok]), r[ok] * np.sin(angles[ok])))

    def _remember_scan(self, scan: Any) -> None:
        if self._shield:
            self._scan = scan

    def step(self, run: Any, report: Any, action: int) -> AgentOutcome:
        """Observation, termination and reward after ``run`` executed ``action`` (as
        :meth:`command` turned it into a command)."""
        v, w = (0.0, self._spin) if self.shielded else self.commands[int(action)]  # |ω| only
        shielded = self.shielded
        self._remember_scan(report.scan)
        # ‖v‖ > 0 of eq. 12, "velocity commands are active": the commanded twist, so an
        # in-place turn (extended actions) counts as motion; the paper's actions always move
        moving = math.hypot(v, w)
        lidar = self._sampler(report.scan.ranges)
        reason: str | None = None
        if self.guide is not None:
            self.guide.update(run)
        if self.lsd_enabled:
            if self._lidar_detector:
                vector = self._lsd_vector(report, lidar)
                if v == 0.0:
                    # An in-place turn (extended actions only): a disc robot can always turn,
                    # and 24 beams a few degrees apart look alike, so the frame restarts
                    # eq. 9's count instead of counting as static.
                    self.lsd.lidar.reset()
                reason = self.lsd.update(vector, report.delta_area, self.dt, moving)
            elif self.lsd.map.update(report.delta_area, self.dt, moving):
                reason = MAP_STAGNATION
            if self._frontier_lsd:
                reason = self._frontier_reason(reason, float(report.time))
        if report.collided or (self._clearance > 0 and self._too_close(report)):
            reason = COLLISION
        if (reason is None and self.success_coverage is not None
                and report.coverage >= self.success_coverage):
            reason = SUCCESS
        penalised = reason is not None and reason in self._penalised
        terms = reward_from_config(self.reward_kind, report.delta_area, report.distance,
                                   report.d_opt, penalised, self.config.reward)
        info = self._info(report)
        info.update(
            reward_base=terms.base,
            reward_uncertainty=terms.uncertainty,
            path_penalty=terms.path_penalty,
            efficiency=terms.efficiency,
            reward_branch=terms.branch,
            action_name=self.action_names[int(action)],
            shielded=shielded,
        )
        return AgentOutcome(self._observation(run, lidar), reason, terms, info)

    # ------------------------------------------------------------------------ helpers
    def _frontier_reason(self, reason: str | None, time: float) -> str | None:
        guide = self.guide
        assert guide is not None  # built whenever the frontier reference is on
        state = guide.state
        progress = self._progress.update(time, state.goal_id, state.distance, state.has_goal)
        if reason == MAP_STAGNATION and progress:
            reason = None
        if reason is None and state.finished:
            reason = EXPLORED
        return reason

    def _lsd_vector(self, report: Any, lidar: np.ndarray) -> np.ndarray:
        if self._full_sampler is None:
            return lidar
        return self._full_sampler(report.scan.ranges)

    def _observation(self, run: Any, lidar: np.ndarray) -> dict[str, np.ndarray]:
        obs = {
            "lidar": lidar.astype(np.float32),
            "coverage": np.array([coverage_observation(run, self.config.env.coverage_ratio)],
                                 dtype=np.float32),
        }
        if self._frontier_obs:
            obs["guide"] = self._guide_vector()
        return obs

    def _guide_vector(self) -> np.ndarray:
        guide = self.guide
        assert guide is not None
        s = guide.state
        if not s.has_goal:
            return np.array([0.0, 0.0, 1.0, 1.0], dtype=np.float32)
        scaled = min(s.distance / float(self.config.env.guide_range), 1.0)
        return np.array([math.cos(s.bearing), math.sin(s.bearing), scaled, 0.0],
                        dtype=np.float32)

    def _too_close(self, report: Any) -> bool:
        x, y = float(report.true_pose[0]), float(report.true_pose[1])
        return not self.world.is_free_pose(x, y, self._footprint + self._clearance)

    def _info(self, report: Any) -> dict[str, Any]:
        est = report.estimate
        info: dict[str, Any] = {
            "coverage": report.coverage,
            "delta_area": report.delta_area,
            "distance": report.distance,
            "d_opt": report.d_opt,
            "collided": report.collided,
            "true_pose": np.asarray(report.true_pose, dtype=np.float64).copy(),
            "estimated_pose": np.asarray(est.pose, dtype=np.float64).copy(),
            "covariance": np.asarray(est.covariance, dtype=np.float64).copy(),
            "time": report.time,
            "step": report.step,
            "lsd_similarity": self.lsd.lidar.similarity,
            "lsd_counter": self.lsd.lidar.counter,
            "lsd_stagnant_time": self.lsd.map.stagnant_time,
        }
        if self.guide is not None:
            s = self.guide.state
            info.update(guide_bearing=s.bearing, guide_distance=s.distance,
                        guide_has_goal=s.has_goal, guide_finished=s.finished)
        return info

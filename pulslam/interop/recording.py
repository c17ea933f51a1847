"""Simulated episodes for recording: simple seeded driving behaviours and the episode loop.

Behaviours (``command(scan) -> (v, ω)``, m/s and rad/s, from the latest scan only):

* ``wander`` — drive forward at ``speed`` with a slowly drifting turn rate (redrawn every
  1–3 s); when a return in the ±35° front sector is closer than ``clearance``, turn in place
  towards the more open half of the scan until the front is clear.
* ``random`` — hold a random ``(v, ω)`` (``v`` in ``[0, speed]``, ``|ω| ≤ turn_rate``) for
  1–4 s, with the same obstacle avoidance.
* ``frontier`` / ``rrt`` — the exploration baselines of :mod:`pulslam.explore`, planning on
  the map of the ``oracle`` SLAM backend (true poses), so the recorded drive explores the
  world; the episode ends early when the explorer reports it is done.

Each behaviour owns a ``numpy.random.Generator`` handed in, so the same seed gives the same
episode bit for bit (the simulator is seeded separately, from the same seed).
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from pulslam.errors import InvalidArgumentError, UnknownNameError
from pulslam.types import Odometry, Pose, Scan

if TYPE_CHECKING:
    from pulslam.sims.config import SimConfig
    from pulslam.sims.simulator import SimStep
    from pulslam.sims.world import World

FRONT_HALF_ANGLE = math.radians(35.0)


def _front_min(scan: Scan) -> float:
    ang = np.asarray(wrap(scan.angles))
    r = np.asarray(scan.ranges, dtype=np.float64)
    front = (np.abs(ang) <= FRONT_HALF_ANGLE) & np.isfinite(r)
    return float(r[front].min()) if np.any(front) else math.inf


def _open_side(scan: Scan) -> float:
    """+1 when the left half (positive angles) is more open than the right, else −1."""
    ang = np.asarray(wrap(scan.angles))
    r = np.where(np.isfinite(scan.ranges), scan.ranges, scan.range_max)
    r = np.nan_to_num(r, nan=0.0)
    left = r[(ang > 0) & (ang < math.pi * 0.75)].mean() if np.any(ang > 0) else 0.0
    right = r[(ang < 0) & (ang > -math.pi * 0.75)].mean() if np.any(ang < 0) else 0.0
    return 1.0 if left >= right else -1.0


def wrap(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to (−π, π]."""
    return np.pi - np.mod(np.pi - np.asarray(a, dtype=np.float64), 2.0 * np.pi)


@dataclass
class _Avoid:
    """Turn-in-place state shared by the behaviours."""

    clearance: float
    turn_rate: float
    direction: float = 0.0

    def command(self, scan: Scan) -> tuple[float, float] | None:
        blocked = _front_min(scan) < self.clearance
        if not blocked:
            self.direction = 0.0
            return None
        if self.direction == 0.0:
            self.direction = _open_side(scan)
        return 0.0, self.direction * self.turn_rate


class WanderBehaviour:
    """Forward drive with a drifting turn rate and turn-in-place obstacle avoidance."""

    def __init__(self, rng: np.random.Generator, dt: float, *, speed: float = 0.18,
                 turn_rate: float = 0.8, clearance: float = 0.45) -> None:
        self.rng, self.dt, self.speed = rng, dt, speed
        self.avoid = _Avoid(clearance, turn_rate)
        self.omega = 0.0
        self.hold = 0

    def command(self, scan: Scan) -> tuple[float, float]:
        """``(v, ω)`` for the next step given the latest scan."""
        turn = self.avoid.command(scan)
        if turn is not None:
            return turn
        if self.hold <= 0:
            self.omega = float(self.rng.uniform(-0.4, 0.4))
            self.hold = int(self.rng.integers(int(1.0 / self.dt), int(3.0 / self.dt) + 1))
        self.hold -= 1
        return self.speed, self.omega


class RandomBehaviour:
    """Random ``(v, ω)`` held for 1–4 s, with turn-in-place obstacle avoidance."""

    def __init__(self, rng: np.random.Generator, dt: float, *, speed: float = 0.2,
                 turn_rate: float = 1.0, clearance: float = 0.45) -> None:
        self.rng, self.dt, self.speed, self.turn_rate = rng, dt, speed, turn_rate
        self.avoid = _Avoid(clearance, turn_rate)
        self.cmd = (0.0, 0.0)
        self.hold = 0

    def command(self, scan: Scan) -> tuple[float, float]:
        """``(v, ω)`` for the next step given the latest scan."""
        turn = self.avoid.command(scan)
        if turn is not None:
            return turn
        if self.hold <= 0:
            self.cmd = (float(self.rng.uniform(0.0, self.speed)),
                        float(self.rng.uniform(-self.turn_rate, self.turn_rate)))
            self.hold = int(self.rng.integers(int(1.0 / self.dt), int(4.0 / self.dt) + 1))
        self.hold -= 1
        return self.cmd


BEHAVIOURS: dict[str, Callable[..., WanderBehaviour | RandomBehaviour]] = {
    "wander": WanderBehaviour,
    "random": RandomBehaviour,
}
"""Reactive behaviour name → class (a constant table, not run state)."""

EXPLORER_POLICIES = ("frontier", "rrt")
"""Policies driven by an explorer of :mod:`pulslam.explore` on an oracle-SLAM map."""

POLICIES = (*BEHAVIOURS, *EXPLORER_POLICIES)


class _RecordingBackend:
    """A SLAM backend wrapper that keeps every ``(scan, odometry)`` handed to ``update``."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.odometry: list[Odometry] = []
        self._reset_takes_scan = "scan" in inspect.signature(inner.reset).parameters

    def reset(self, pose: Pose, scan: Scan | None = None) -> Any:
        self.odometry.clear()
        if self._reset_takes_scan:
            return self.inner.reset(pose, scan=scan)
        return self.inner.reset(pose)

    def update(self, scan: Scan, odometry: Odometry, true_pose: Pose | None = None) -> Any:
        self.odometry.append(odometry)
        return self.inner.update(scan, odometry, true_pose)

    def trajectory(self) -> Any:
        return self.inner.trajectory()

    @property
    def grid(self) -> Any:
        return self.inner.grid

    def d_optimality(self) -> float:
        return float(self.inner.d_optimality())

    def __getattr__(self, name: str) -> Any:  # anything else the explorer asks the backend
        return getattr(self.inner, name)


def simulate_episode(
    world: World,
    *,
    n_steps: int,
    seed: int = 0,
    start: Pose | None = None,
    policy: str = "wander",
    config: SimConfig | None = None,
) -> list[SimStep]:
    """Drive ``policy`` for ``n_steps`` simulator steps; return the reset step and every step.

    The simulator and the behaviour draw from two generators seeded from ``seed``
    (``SeedSequence(seed).spawn(2)``).
    """
    from pulslam.sims.simulator import Simulator

    if policy not in POLICIES:
        raise UnknownNameError(f"unknown policy {policy!r}; known: {', '.join(POLICIES)}")
    if n_steps < 1:
        raise InvalidArgumentError(f"steps {n_steps}: need at least 1")
    sim_seq, policy_seq = np.random.SeedSequence(seed).spawn(2)
    if policy in EXPLORER_POLICIES:
        return _explorer_episode(world, n_steps, int(sim_seq.generate_state(1)[0]),
                                 int(policy_seq.generate_state(1)[0]), start, policy, config)
    sim = Simulator(world, config=config, seed=int(sim_seq.generate_state(1)[0]))
    behaviour = BEHAVIOURS[policy](np.random.default_rng(policy_seq), sim.dt)
    steps = [sim.reset(pose=start)]
    for _ in range(n_steps):
        v, omega = behaviour.command(steps[-1].scan)
        steps.append(sim.step(v, omega))
    return steps


def _explorer_episode(world: World, n_steps: int, sim_seed: int, policy_seed: int,
                      start: Pose | None, policy: str, config: SimConfig | None) -> list[SimStep]:
    """Drive an explorer through :class:`pulslam.run.ExplorationRun`, recording every step."""
    from pulslam.config import PulslamConfig
    from pulslam.explore.base import make_explorer
    from pulslam.run import ExplorationRun
    from pulslam.sims.simulator import SimStep
    from pulslam.slam.base import make_backend

    cfg = PulslamConfig() if config is None else PulslamConfig(sim=config)
    backend = _RecordingBackend(make_backend("oracle", cfg.slam))
    run = ExplorationRun(world, backend=backend, config=cfg, seed=sim_seed, start=start)
    explorer = make_explorer(policy, cfg, seed=policy_seed)
    first = run.reset(seed=sim_seed)
    zero = Odometry(np.zeros(3), cfg.sim.robot.odometry.min_variance * np.eye(3), 0.0)
    steps = [SimStep(first.scan, zero, first.collided, first.true_pose, first.time)]
    explorer.reset(run)
    for _ in range(n_steps):
        cmd = explorer.command(run)
        if cmd is None:
            break
        report = run.step(*cmd)
        steps.append(SimStep(report.scan, backend.odometry[-1], report.collided,
                             report.true_pose, report.time))
    return steps

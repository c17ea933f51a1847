"""A scripted, deterministic reactive drive for SLAM tests and benchmarks.

:class:`ReactiveDriver` turns the latest scan into ``(v, ω)``: drive at ``speed`` steering
toward the more open side; when the front sector is blocked, turn in place (keeping the turn
direction until the front is clear). It reads only the scan (no randomness), so a drive is
reproducible from the simulator's seed.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pulslam.types import Scan


class ReactiveDriver:
    """Wall-avoiding wanderer.

    Args:
        speed: forward speed in the open, m/s.
        turn_rate: in-place turn rate when blocked, rad/s.
        clearance: nearest return in the front sector (±35°) that counts as blocked, m.
        steer_gain: rad/s of steering per metre of left-minus-right mean clearance.
    """

    def __init__(self, speed: float = 0.2, turn_rate: float = 0.8, clearance: float = 0.5,
                 steer_gain: float = 0.4) -> None:
        self.speed, self.turn_rate = speed, turn_rate
        self.clearance, self.steer_gain = clearance, steer_gain
        self._turning = 0.0

    def command(self, scan: Scan) -> tuple[float, float]:
        """``(v [m/s], ω [rad/s])`` for the next step from ``scan`` (robot frame)."""
        r = np.where(np.isfinite(scan.ranges), scan.ranges, scan.range_max)
        a = np.angle(np.exp(1j * np.asarray(scan.angles)))
        front = np.abs(a) <= np.radians(35)
        left = (a > np.radians(20)) & (a <= np.radians(90))
        right = (a < -np.radians(20)) & (a >= -np.radians(90))
        f = float(r[front].min()) if np.any(front) else float(scan.range_max)
        lm = float(r[left].mean()) if np.any(left) else 0.0
        rm = float(r[right].mean()) if np.any(right) else 0.0
        if f < self.clearance or (self._turning and f < 1.5 * self.clearance):
            if not self._turning:
                self._turning = self.turn_rate if lm >= rm else -self.turn_rate
            return 0.0, self._turning
        self._turning = 0.0
        steer = float(np.clip(self.steer_gain * (lm - rm), -0.4, 0.4))
        slow = min(1.0, (f - self.clearance) / 0.5 + 0.4)
        return self.speed * slow, steer


def scripted_drive(world: str = "env4", steps: int = 2000, seed: int = 0) -> tuple[Any, list[Any]]:
    """Drive a :class:`~pulslam.sims.Simulator` in ``world`` with a :class:`ReactiveDriver`.

    Returns:
        ``(start, steps)``: the reset :class:`~pulslam.sims.SimStep` and the ``steps``
        simulator steps that followed (the SLAM tests' and benchmarks' common drive).
    """
    from pulslam.sims import Simulator, load_world

    sim = Simulator(load_world(world), seed=seed)
    start = sim.reset()
    driver = ReactiveDriver()
    out, st = [], start
    for _ in range(steps):
        st = sim.step(*driver.command(st.scan))
        out.append(st)
    return start, out

"""``example-bumper``: drive straight, turn left in place while a return is close ahead.

An explorer is any object with ``reset(run)`` and ``command(run) -> (v, ω) | None``; the
entry point names a factory ``make(config=None, seed=None, **kwargs)``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pulslam.explore.base import latest_scan


class Bumper:
    """Reactive explorer: forward at ``speed`` m/s, turn at ``turn_rate`` rad/s near obstacles.

    It ends the episode itself (``command`` returns ``None``, reason ``"done"``) after
    ``max_steps`` commands.
    """

    def __init__(self, speed: float = 0.2, turn_rate: float = 0.8, clearance: float = 0.45,
                 max_steps: int = 400) -> None:
        self.speed, self.turn_rate = speed, turn_rate
        self.clearance, self.max_steps = clearance, max_steps
        self.termination_reason: str | None = None
        self._steps = 0

    def reset(self, run: Any) -> None:
        """Start a new episode."""
        self._steps = 0
        self.termination_reason = None

    def command(self, run: Any) -> tuple[float, float] | None:
        """``(v, ω)`` for the next step, or ``None`` once ``max_steps`` were given."""
        if self._steps >= self.max_steps:
            self.termination_reason = "done"
            return None
        self._steps += 1
        scan = latest_scan(run)
        if scan is None:
            return self.speed, 0.0
        ranges = np.asarray(scan.ranges, dtype=np.float64)
        angles = np.asarray(scan.angles, dtype=np.float64)
        close = np.isfinite(ranges) & (ranges < self.clearance) & (np.abs(angles) < 1.0)
        if not close.any():
            return self.speed, 0.0
        # Turn away from the side the nearest close return is on.
        nearest = angles[close][np.argmin(ranges[close])]
        return 0.0, -self.turn_rate if nearest > 0 else self.turn_rate


def make_bumper(config: Any = None, seed: int | None = None, **kwargs: Any) -> Bumper:
    """Factory of the ``example-bumper`` entry point (``config`` and ``seed`` unused)."""
    return Bumper(**kwargs)

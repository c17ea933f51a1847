"""Lightweight Stagnation Detection (LSD), eq. 6–12 of the paper.

Two detectors, combined by :class:`LSD`:

**Lidar static anomaly detection** (eq. 6–10). For consecutive normalised scans
``ŝ_t, ŝ_{t−1}``::

    cos(t) = <ŝ_t, ŝ_{t−1}> / (‖ŝ_t‖ ‖ŝ_{t−1}‖)             (eq. 6–7)
    I(t)   = 1 if cos(t) > α else 0                          (eq. 8)
    C(t)   = C(t−1) + 1 if I(t) = 1 else 0                   (eq. 9)
    F(t)   = 1 if C(t) >= Ω else 0                           (eq. 10)

**Map update stagnation detection** (eq. 11–12)::

    ċ_t  = Δc_t / Δt                                         (eq. 11)
    S(t) = 1 if (∀τ ∈ [t−T, t]: ċ_τ < ε) ∧ (‖v‖ > 0) else 0
    ε    = β · A_env / T_max                                  (eq. 12)

Choices where the paper is silent (``docs/paper-choices.md``):

- The first frame after a reset has no predecessor: ``I = 0``, ``C = 0``.
- If exactly one of the two scans has zero norm, ``cos = 0``; if both do, ``cos = 1``
  (identical). Normalised scans are never all zero in practice (``inf`` → 1).
- Eq. 12's ``ĉ_τ`` (a different symbol from eq. 11's ``ċ_t``) is read as the mean expansion
  rate over the window ``T`` (``rate="window"``, default): the detector fires once the map grew
  by less than ``ε·T`` in the last ``T`` seconds. ``rate="step"`` compares every step's
  ``ċ_τ`` with ``ε`` instead (see :class:`MapUpdateStagnationDetector` for why that almost
  never fires on 5 cm cells).
- ``T`` is in seconds of simulated time (Table 1 gives "20" without a unit). The condition can
  hold only once the window covers ``T`` seconds: with ``Δt = 0.2 s`` and ``T = 20 s`` not
  before the 100th step (of the episode, or of the stagnant run under ``rate="step"``).
- ``‖v‖ > 0`` is the *commanded* linear speed at step ``t`` (``motion="now"``, the equation read
  literally). ``motion="window"`` instead requires a non-zero command on every step of the
  window (a step with zero command restarts it).
"""

from __future__ import annotations

import math
from collections import deque
from typing import TYPE_CHECKING, Literal

import numpy as np

from pulslam.errors import InvalidArgumentError
from pulslam.reward import check_increment_floor, floored_increment
from pulslam.types import FloatArray

if TYPE_CHECKING:
    from pulslam.config import LSDConfig
    from pulslam.sims import World

LIDAR_STATIC = "lidar_static"
"""Reason returned by :meth:`LSD.update` when the lidar flag ``F(t)`` is raised."""
MAP_STAGNATION = "map_stagnation"
"""Reason returned by :meth:`LSD.update` when the map stagnation state ``S(t)`` is 1."""

MotionRule = Literal["now", "window"]
RateRule = Literal["window", "step"]


def check_alpha(alpha: float) -> float:
    """Validate the similarity threshold ``α ∈ (0, 1)``."""
    alpha = float(alpha)
    if not 0.0 < alpha < 1.0:
        raise InvalidArgumentError(f"alpha (similarity threshold) must be in (0, 1), got {alpha!r}")
    return alpha


def check_omega(omega: int) -> int:
    """Validate the continuity threshold ``Ω ∈ Z⁺``."""
    if isinstance(omega, bool) or int(omega) != omega or omega < 1:
        raise InvalidArgumentError(
            f"omega (continuity threshold) must be an integer >= 1, got {omega!r}"
        )
    return int(omega)


def _check_positive(name: str, value: float, what: str) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise InvalidArgumentError(f"{name} ({what}) must be a finite number > 0, got {value!r}")
    return value


def cosine_similarity(a: FloatArray, b: FloatArray) -> float:
    """``cos`` of eq. 6–7 between two equal-length vectors (zero-norm rule in module notes)."""
    na = math.sqrt(float(np.dot(a, a)))
    nb = math.sqrt(float(np.dot(b, b)))
    if na == 0.0 or nb == 0.0:
        return 1.0 if na == nb else 0.0
    return float(np.dot(a, b)) / (na * nb)


def epsilon(area_env: float, t_max: float, beta: float = 0.05) -> float:
    """Minimum effective exploration rate ``ε = β · A_env / T_max`` of eq. 12, in m²/s.

    Args:
        area_env: ``A_env``, estimated environment area, m².
        t_max: ``T_max``, typical exploration time of the environment, s.
        beta: empirical coefficient ``β`` (Table 1: 0.05).
    """
    area_env = _check_positive("area_env", area_env, "A_env, m²")
    t_max = _check_positive("t_max", t_max, "T_max, s")
    beta = _check_positive("beta", beta, "stagnation threshold factor β")
    return beta * area_env / t_max


class LidarStaticDetector:
    """Lidar static anomaly detection, eq. 6–10.

    Args:
        alpha: similarity threshold ``α ∈ (0, 1)`` (Table 1: 0.98).
        omega: continuity threshold ``Ω >= 1`` frames (Table 1: 10).

    Attributes:
        counter: the static state counter ``C(t)``.
        similarity: ``cos(t)`` of the last update (``nan`` before the second frame).
    """

    def __init__(self, alpha: float = 0.98, omega: int = 10) -> None:
        self.alpha = check_alpha(alpha)
        self.omega = check_omega(omega)
        self.counter = 0
        self.similarity = math.nan
        self._previous: FloatArray | None = None
        self._previous_norm = 0.0

    def reset(self) -> None:
        """Forget the previous frame and zero the counter."""
        self.counter = 0
        self.similarity = math.nan
        self._previous = None
        self._previous_norm = 0.0

    def update(self, normalised_scan: FloatArray) -> bool:
        """Consume ``ŝ_t`` (``(N,)`` floats, normally in [0, 1]) and return the flag ``F(t)``."""
        scan = np.asarray(normalised_scan, dtype=np.float64)
        if scan.ndim != 1 or scan.size == 0 or not math.isfinite(float(np.sum(scan))):
            raise InvalidArgumentError(
                "normalised_scan must be a non-empty 1-D array of finite numbers, got shape "
                f"{scan.shape}"
            )
        previous = self._previous
        if previous is not None and previous.shape != scan.shape:
            raise InvalidArgumentError(
                f"normalised_scan has {scan.size} beams but the previous frame had "
                f"{previous.size}; call reset() between sensors"
            )
        self._previous = scan.copy()
        norm = math.sqrt(float(np.dot(scan, scan)))
        prev_norm, self._previous_norm = self._previous_norm, norm
        if previous is None:
            self.similarity = math.nan
            self.counter = 0
            return False
        if norm == 0.0 or prev_norm == 0.0:
            self.similarity = 1.0 if norm == prev_norm else 0.0
        else:
            self.similarity = float(np.dot(scan, previous)) / (norm * prev_norm)
        self.counter = self.counter + 1 if self.similarity > self.alpha else 0
        return self.counter >= self.omega


class MapUpdateStagnationDetector:
    """Map update stagnation detection, eq. 11–12.

    Args:
        epsilon: minimum effective exploration rate ``ε`` in m²/s (see :func:`epsilon`).
        window: ``T``, seconds of simulated time the rate must stay below ``ε`` (Table 1: 20).
        motion: ``"now"`` (eq. 12 literally: the command at ``t`` is non-zero) or ``"window"``
            (non-zero on every step of the window).
        rate: what ``ĉ_τ < ε`` tests. ``"window"`` (default): the mean expansion rate over the
            last ``T`` seconds, i.e. the map grew by less than ``ε·T`` m² in ``T`` seconds.
            ``"step"``: the per-step rate ``ċ_τ = Δc_τ/Δt`` of eq. 11 on every step of the
            window. With 5 cm cells and ``Δt = 0.2 s`` a single new cell is a rate of
            0.0125 m²/s, above env1's ``ε`` of 0.012 m²/s, so under ``"step"`` the few cells
            that sensor noise keeps adding to a finished map restart the window and the
            detector almost never fires; the mean rate is the "time-cumulative" reading.

    Attributes:
        stagnant_time: seconds of the current stagnant run (``"step"``) or, for ``"window"``,
            seconds the window covers so far (``T`` once full) while it is below ``ε``, else 0.
        rate: the rate compared with ``ε`` at the last update, m²/s (``ċ_t`` for
            ``"step"``; the window's mean, over the time covered so far, for ``"window"``).
    """

    def __init__(
        self,
        epsilon: float,
        window: float = 20.0,
        motion: MotionRule = "now",
        rate: RateRule = "window",
        increment_floor: float = 0.0,
    ) -> None:
        self.epsilon = _check_positive("epsilon", epsilon, "minimum exploration rate ε, m²/s")
        self.increment_floor = check_increment_floor(increment_floor)
        self.window = _check_positive("window", window, "stagnation window T, s")
        if motion not in ("now", "window"):
            raise InvalidArgumentError(f"motion must be 'now' or 'window', got {motion!r}")
        if rate not in ("window", "step"):
            raise InvalidArgumentError(f"rate must be 'window' or 'step', got {rate!r}")
        self.motion: MotionRule = motion
        self.rate_rule: RateRule = rate
        self._tolerance = 1e-9 * max(1.0, self.window)
        self.stagnant_time = 0.0
        self.rate = math.nan
        # window mode: (dt, Δc) of the steps covering the last T seconds, and their sums
        self._steps: deque[tuple[float, float]] = deque()
        self._covered = 0.0
        self._area = 0.0

    def reset(self) -> None:
        """Restart the window."""
        self.stagnant_time = 0.0
        self.rate = math.nan
        self._steps.clear()
        self._covered = 0.0
        self._area = 0.0

    def update(self, delta_area: float, dt: float, commanded_speed: float) -> bool:
        """Consume one step and return ``S(t)``.

        Args:
            delta_area: ``Δc_t``, newly added map area this step, m² (raw: the detector's
                ``increment_floor`` is applied here).
            dt: ``Δt``, length of the step, s (> 0).
            commanded_speed: ``‖v‖`` of the velocity command of this step, m/s.
        """
        dt = _check_positive("dt", dt, "step length Δt, s")
        delta_area = float(delta_area)
        if math.isnan(delta_area):
            raise InvalidArgumentError("delta_area must be a number, got nan")
        delta_area = floored_increment(delta_area, self.increment_floor)
        moving = abs(float(commanded_speed)) > 0.0
        if self.rate_rule == "step":
            self.rate = delta_area / dt
            if self.rate < self.epsilon and (moving or self.motion == "now"):
                self.stagnant_time += dt
            else:
                self.stagnant_time = 0.0
            return moving and self.stagnant_time >= self.window - self._tolerance
        return self._update_window(delta_area, dt, moving)

    def _update_window(self, delta_area: float, dt: float, moving: bool) -> bool:
        if not moving and self.motion == "window":  # a pause restarts the window
            self.reset()
            self.rate = delta_area / dt
            return False
        self._steps.append((dt, delta_area))
        self._covered += dt
        self._area += delta_area
        # keep the fewest newest steps that still cover T seconds
        while self._steps and self._covered - self._steps[0][0] >= self.window - self._tolerance:
            old_dt, old_area = self._steps.popleft()
            self._covered -= old_dt
            self._area -= old_area
        self.rate = self._area / self._covered
        below = self.rate < self.epsilon
        self.stagnant_time = self._covered if below else 0.0
        return moving and below and self._covered >= self.window - self._tolerance


def window_seconds(cfg: LSDConfig, dt: float | None) -> float:
    """``T`` of ``cfg`` in seconds: ``cfg.window``, or ``cfg.window · dt`` for ``"steps"``."""
    if cfg.window_unit == "seconds":
        return float(cfg.window)
    if dt is None or not (math.isfinite(dt) and dt > 0):
        raise InvalidArgumentError(
            f"lsd.window_unit = 'steps' needs the control period dt > 0 s, got {dt!r}"
        )
    return float(cfg.window) * float(dt)


class LSD:
    """Lightweight Stagnation Detection: both detectors, updated every step.

    Args:
        alpha, omega: the lidar detector's ``α`` and ``Ω``.
        window, epsilon: the map detector's ``T`` (s) and ``ε`` (m²/s).
        motion: the map detector's motion rule (``"now"`` | ``"window"``).
        rate: the map detector's rate rule (``"window"`` | ``"step"``).
        increment_floor: the map detector's noise floor of ``Δc_t``, m² (0 = literal).
    """

    def __init__(
        self,
        alpha: float = 0.98,
        omega: int = 10,
        window: float = 20.0,
        epsilon: float = 1e-3,
        motion: MotionRule = "now",
        rate: RateRule = "window",
        increment_floor: float = 0.0,
    ) -> None:
        self.lidar = LidarStaticDetector(alpha, omega)
        self.map = MapUpdateStagnationDetector(epsilon, window, motion, rate, increment_floor)

    @classmethod
    def from_config(cls, cfg: LSDConfig, world: World, dt: float | None = None) -> LSD:
        """Build from an ``LSDConfig`` and a world's ``A_env`` / ``T_max`` (for ``ε``).

        ``dt`` (the control period, s) converts ``cfg.window`` when ``cfg.window_unit`` is
        ``"steps"``; it is required then and ignored for ``"seconds"``.
        """
        eps = epsilon(world.area_env, world.t_max, cfg.beta)
        return cls(cfg.alpha, cfg.omega, window_seconds(cfg, dt), eps, cfg.motion, cfg.rate,
                   cfg.increment_floor)

    def reset(self) -> None:
        """Reset both detectors (call at every episode start)."""
        self.lidar.reset()
        self.map.reset()

    def update(
        self,
        normalised_scan: FloatArray,
        delta_area: float,
        dt: float,
        commanded_speed: float,
    ) -> str | None:
        """Update both detectors; return ``"lidar_static"``, ``"map_stagnation"`` or ``None``.

        When both fire on the same step the lidar reason is returned.
        """
        static = self.lidar.update(normalised_scan)
        stagnant = self.map.update(delta_area, dt, commanded_speed)
        if static:
            return LIDAR_STATIC
        if stagnant:
            return MAP_STAGNATION
        return None

"""Rewards of the paper: PUR (eq. 1–2) and the DA-SLAM ablation baseline.

Pure functions of one step's numbers, so they can be tested against hand-computed values
and reused outside the gymnasium environment.

Eq. 1 (path-uncertainty co-optimisation reward, PUR)::

    R_t = 1 + tanh(η / f(Σ)) + P_t     if Δc_t > 0
          0.001 + P_t                  else if not done
          −100                         otherwise

Eq. 2 (path penalty)::

    P_t = −0.1 · d_t    if η_t < 0.001 and d_t > 0.001
          0             otherwise,      with η_t = Δc_t / d_t

``η`` (the scale factor, Table 1: 1) and ``η_t`` (the exploration efficiency) are different
quantities; the paper uses the scale factor inside ``tanh``. ``Δc_t`` is the newly added map
area in m², ``d_t`` the distance moved in m and ``f(Σ)`` the D-optimality of the pose
covariance.

Choices where the paper is silent (``docs/paper-choices.md``):

- **Branch order.** A terminating step (``done``: collision or LSD) takes the −100 branch even
  when ``Δc_t > 0`` (``done_first=True``, default), as the paper's text says termination is
  penalised; ``done_first=False`` evaluates the cases literally top to bottom.
- **η_t when d_t = 0.** The penalty needs ``d_t > 0.001``, so ``η_t`` is only divided out when
  ``d_t > 0``; it is reported as ``+inf`` (``Δc_t > 0``), ``0`` (``Δc_t = 0``) or ``−inf``.
- **f(Σ) = 0** (a perfect estimate, e.g. the oracle backend): ``tanh(η/0⁺) = 1`` (the limit).
- **DA-SLAM** = eq. 1 without ``P_t``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from pulslam.config import RewardConfig
from pulslam.errors import InvalidArgumentError, UnknownNameError

PROGRESS = "progress"
"""Branch name of eq. 1's first case (the map grew)."""
IDLE = "idle"
"""Branch name of eq. 1's second case (no new area, episode continues)."""
TERMINAL = "terminal"
"""Branch name of eq. 1's third case (episode terminated by collision or LSD)."""

_DEFAULT = RewardConfig()  # the paper's constants; the functions' defaults come from here


@dataclass(frozen=True)
class RewardTerms:
    """One step's reward and every term it is made of.

    Attributes:
        total: the reward ``R_t``.
        branch: which case of eq. 1 applied: ``"progress"``, ``"idle"`` or ``"terminal"``.
        base: the constant of the branch (``1``, ``0.001`` or ``−100``).
        uncertainty: ``tanh(η / f(Σ))`` in the progress branch, else 0.
        path_penalty: ``P_t`` of eq. 2 as applied (0 in the terminal branch and for DA-SLAM).
        efficiency: ``η_t = Δc_t / d_t`` in m²/m (see the module notes for ``d_t = 0``).
    """

    total: float
    branch: str
    base: float
    uncertainty: float
    path_penalty: float
    efficiency: float

    def as_dict(self) -> dict[str, float | str]:
        """The terms as a plain dict (for gymnasium's ``info``)."""
        return asdict(self)


def _check_finite(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise InvalidArgumentError(f"{name} must be a finite number, got {value!r}")
    return value


def _check_distance(distance: float) -> float:
    distance = _check_finite("distance", distance)
    if distance < 0:
        raise InvalidArgumentError(f"distance must be >= 0 (metres), got {distance!r}")
    return distance


def floored_increment(delta_area: float, floor: float) -> float:
    """``Δc_t`` with a noise floor: a ``delta_area`` (m²) within ``±floor`` counts as 0.

    ``floor = 0`` (the default of ``reward.increment_floor`` and ``lsd.increment_floor``)
    keeps the paper's literal ``Δc_t``. A positive floor stops the single cells that sensor
    noise keeps revealing (wall cells hit a little deeper, free cells at the known area's edge) from
    counting as exploration progress once the map is complete: with the LDS-01 noise model
    they add 2 cells (0.005 m²) per step on average, 10 at the 99th percentile, while real
    exploration adds a median of 42. The band is symmetric: a map re-rendered after a loop
    closure can lose a few cells, the same noise with the other sign.
    """
    return 0.0 if abs(delta_area) <= check_increment_floor(floor) else delta_area


def check_increment_floor(floor: float) -> float:
    """``floor`` as a float if it is a finite number >= 0 (m²), else a clear error."""
    if floor < 0.0 or not math.isfinite(floor):
        raise InvalidArgumentError(
            f"map increment floor must be a finite number >= 0, got {floor!r}"
        )
    return float(floor)


def efficiency(delta_area: float, distance: float) -> float:
    """Exploration efficiency ``η_t = Δc_t / d_t`` (m²/m) of eq. 2.

    For ``d_t = 0`` the ratio is reported as ``+inf`` / ``0`` / ``−inf`` following the sign of
    ``Δc_t`` (eq. 2 never penalises then, since it requires ``d_t > 0.001``).
    """
    delta_area = _check_finite("delta_area", delta_area)
    distance = _check_distance(distance)
    if distance > 0.0:
        return delta_area / distance
    if delta_area > 0.0:
        return math.inf
    if delta_area < 0.0:
        return -math.inf
    return 0.0


def path_penalty(
    delta_area: float,
    distance: float,
    threshold: float = 0.001,
    weight: float = 0.1,
    distance_threshold: float = 0.001,
) -> float:
    """Path penalty ``P_t`` of eq. 2.

    Args:
        delta_area: ``Δc_t``, newly added map area this step, m².
        distance: ``d_t``, distance moved this step, m (>= 0).
        threshold: efficiency threshold on ``η_t`` (strict ``<``), m²/m. Paper: 0.001.
        weight: penalty per metre. Paper: 0.1.
        distance_threshold: minimum distance (strict ``>``) for a penalty, m. Paper: 0.001.

    Returns:
        ``−weight · d_t`` if ``η_t < threshold`` and ``d_t > distance_threshold``, else ``0``.
    """
    delta_area = _check_finite("delta_area", delta_area)
    distance = _check_distance(distance)
    if weight < 0 or threshold < 0 or distance_threshold < 0:
        raise InvalidArgumentError(
            "path_penalty's threshold, weight and distance_threshold must be >= 0, got "
            f"threshold={threshold!r}, weight={weight!r}, distance_threshold={distance_threshold!r}"
        )
    if distance > distance_threshold and delta_area / distance < threshold:
        return -weight * distance
    return 0.0


def uncertainty_term(d_opt: float, eta: float = _DEFAULT.eta) -> float:
    """``tanh(η / f(Σ))`` of eq. 1; ``f(Σ) = 0`` gives the limit 1.

    Raises:
        InvalidArgumentError: if ``d_opt`` is negative or NaN, or ``eta`` is not positive.
    """
    d_opt = float(d_opt)
    if math.isnan(d_opt) or d_opt < 0:
        raise InvalidArgumentError(f"d_opt (the D-optimality f(Σ)) must be >= 0, got {d_opt!r}")
    eta = _check_finite("eta", eta)
    if eta <= 0:
        raise InvalidArgumentError(f"eta (the scale factor η) must be > 0, got {eta!r}")
    if d_opt == 0.0:
        return 1.0
    return math.tanh(eta / d_opt)


def _reward(
    delta_area: float,
    distance: float,
    d_opt: float,
    done: bool,
    eta: float,
    penalty: float | None,
    idle_reward: float,
    terminal_reward: float,
    done_first: bool,
) -> RewardTerms:
    delta_area = _check_finite("delta_area", delta_area)
    eff = efficiency(delta_area, distance)
    uncert = uncertainty_term(d_opt, eta)  # validates even when unused
    p_t = 0.0 if penalty is None else penalty
    if done and (done_first or not delta_area > 0.0):
        return RewardTerms(float(terminal_reward), TERMINAL, float(terminal_reward), 0.0, 0.0, eff)
    if delta_area > 0.0:
        return RewardTerms(1.0 + uncert + p_t, PROGRESS, 1.0, uncert, p_t, eff)
    return RewardTerms(idle_reward + p_t, IDLE, float(idle_reward), 0.0, p_t, eff)


def pur_reward(
    delta_area: float,
    distance: float,
    d_opt: float,
    done: bool,
    eta: float = _DEFAULT.eta,
    *,
    threshold: float = _DEFAULT.efficiency_threshold,
    weight: float = _DEFAULT.penalty_weight,
    distance_threshold: float = _DEFAULT.distance_threshold,
    idle_reward: float = _DEFAULT.idle_reward,
    terminal_reward: float = _DEFAULT.terminal_reward,
    done_first: bool = _DEFAULT.done_first,
) -> RewardTerms:
    """The PUR reward of eq. 1 with the path penalty of eq. 2.

    Args:
        delta_area: ``Δc_t``, newly added map area this step, m².
        distance: ``d_t``, distance moved this step according to the SLAM estimate, m.
        d_opt: ``f(Σ)``, D-optimality of the current pose covariance (>= 0).
        done: the step terminates the episode (collision or LSD), not a success or time limit.
        eta: scale factor ``η`` (Table 1: 1).
        threshold, weight, distance_threshold: eq. 2's constants (0.001, 0.1, 0.001).
        idle_reward: eq. 1's second-branch constant (0.001).
        terminal_reward: eq. 1's third-branch value (−100).
        done_first: a terminating step gets ``terminal_reward`` even when ``Δc_t > 0``
            (default); ``False`` reads eq. 1's cases literally top to bottom.
    """
    p_t = path_penalty(delta_area, distance, threshold, weight, distance_threshold)
    return _reward(delta_area, distance, d_opt, done, eta, p_t, idle_reward, terminal_reward,
                   done_first)


def dasl_reward(
    delta_area: float,
    d_opt: float,
    done: bool,
    eta: float = _DEFAULT.eta,
    *,
    distance: float = 0.0,
    idle_reward: float = _DEFAULT.idle_reward,
    terminal_reward: float = _DEFAULT.terminal_reward,
    done_first: bool = _DEFAULT.done_first,
) -> RewardTerms:
    """The DA-SLAM baseline reward: eq. 1 without the path penalty ``P_t``.

    ``distance`` only feeds the reported ``efficiency``; it never changes the reward.
    """
    return _reward(delta_area, distance, d_opt, done, eta, None, idle_reward, terminal_reward,
                   done_first)


REWARD_KINDS = ("pur", "dasl")
"""Names accepted by :func:`reward_from_config` and the environment's ``reward`` argument."""


def check_reward_kind(kind: str) -> str:
    """Return ``kind`` if it names a reward, else raise :class:`UnknownNameError`."""
    if kind not in REWARD_KINDS:
        raise UnknownNameError(f"unknown reward {kind!r}; known rewards: {', '.join(REWARD_KINDS)}")
    return kind


def reward_from_config(
    kind: str,
    delta_area: float,
    distance: float,
    d_opt: float,
    done: bool,
    config: RewardConfig,
) -> RewardTerms:
    """Evaluate the reward named ``kind`` (``"pur"`` | ``"dasl"``) with ``config``'s constants.

    ``delta_area`` is the raw map increment; ``config.increment_floor`` is applied here, and
    ``config.uncertainty_scale`` ``f_ref`` multiplies ``η`` (``tanh(η·f_ref / f(Σ))``).
    """
    check_reward_kind(kind)
    delta_area = floored_increment(delta_area, config.increment_floor)
    # tanh(η·f_ref / f(Σ)): f_ref = 1 is eq. 1 literally
    eta = config.eta * config.uncertainty_scale
    penalty = None  # DA-SLAM: eq. 1 without P_t
    if kind == "pur":
        penalty = path_penalty(delta_area, distance, config.efficiency_threshold,
                               config.penalty_weight, config.distance_threshold)
    return _reward(delta_area, distance, d_opt, done, eta, penalty, config.idle_reward,
                   config.terminal_reward, config.done_first)

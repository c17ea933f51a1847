"""Configuration of the simulator (robot, odometry, lidar, faults, time step).

Owned by ``pulslam.sims``. Defaults model a TurtleBot3 Burger with its LDS-01 lidar; every
default that is a choice (not a datasheet value) is listed in ``docs/paper-choices.md``.
"""

from __future__ import annotations

import math
from typing import Literal

from pulslam.config_fields import Section, project_choice, sourced

LDS01_DATASHEET = "LDS-01 lidar datasheet"
TURTLEBOT3_DATASHEET = "TurtleBot3 Burger datasheet"


class OdometryNoiseConfig(Section):
    """The α1…α4 odometry motion model of Probabilistic Robotics (Thrun et al., table 5.6).

    A motion is decomposed into ``rot1`` (turn towards the displacement), ``trans`` and
    ``rot2``; each is perturbed by zero-mean Gaussian noise of variance
    ``σ²_rot1 = α1·rot1² + α2·trans²``, ``σ²_trans = α3·trans² + α4·(rot1² + rot2²)``,
    ``σ²_rot2 = α1·rot2² + α2·trans²``. Defaults (σ ≈ 2.2 % of each rotation, 2 % of each
    translation) are a well-calibrated TurtleBot3 on a hard floor: over a 2,000-step drive the
    dead-reckoned pose drifts by some tens of centimetres.
    """

    alpha1: float = project_choice(5e-4, "rotation noise from rotation, rad²/rad²", ge=0)
    alpha2: float = project_choice(1e-4, "rotation noise from translation, rad²/m²", ge=0)
    alpha3: float = project_choice(4e-4, "translation noise from translation, m²/m²", ge=0)
    alpha4: float = project_choice(1e-5, "translation noise from rotation, m²/rad²", ge=0)
    min_variance: float = project_choice(
        1e-10,
        "floor added to the reported covariance's diagonal (keeps it "
        "invertible when the robot stands still)",
        gt=0,
    )


class SlipConfig(Section):
    """Wheel-slip bursts (a fault, off by default).

    A burst starts with ``probability`` per step and lasts ``steps`` steps; during it the
    robot moves only ``1 − factor`` of its commanded motion while the wheel encoders still
    report the full commanded motion (wheels spinning on the floor).
    """

    probability: float = project_choice(0.0, "chance per step that a burst starts", ge=0, le=1)
    steps: int = project_choice(5, "length of a burst, steps", ge=1)
    factor: float = project_choice(0.5, "fraction of the motion lost while slipping", ge=0, le=1)


class RobotConfig(Section):
    """TurtleBot3-Burger-like differential drive robot."""

    radius: float = project_choice(0.105, "footprint radius, m", gt=0)
    max_linear_speed: float = sourced(
        0.22, TURTLEBOT3_DATASHEET,
        "|v| limit, m/s (TurtleBot3 Burger); commands are clipped",
        gt=0,
    )
    max_angular_speed: float = sourced(
        2.84, TURTLEBOT3_DATASHEET,
        "|ω| limit, rad/s (TurtleBot3 Burger); commands are clipped",
        gt=0,
    )
    collision_tolerance: float = project_choice(
        1e-3, "precision of the stopping point on contact, m", gt=0,
    )
    odometry: OdometryNoiseConfig = OdometryNoiseConfig()
    slip: SlipConfig = SlipConfig()


class LidarFaultConfig(Section):
    """Lidar faults for robustness tests (all off by default)."""

    beam_dropout: float = project_choice(0.0, "chance per beam of no return", ge=0, le=1)
    sector_probability: float = project_choice(
        0.0, "chance per scan that a whole sector returns nothing", ge=0, le=1,
    )
    sector_width: float = project_choice(
        math.pi / 2, "width of a dropped sector, rad", gt=0, le=2 * math.pi,
    )
    freeze_probability: float = project_choice(
        0.0, "chance per step that the lidar freezes (repeats a scan)", ge=0, le=1,
    )
    freeze_steps: int = project_choice(10, "length of a freeze, steps", ge=1)


class LidarConfig(Section):
    """LDS-01-like 360° lidar.

    Beam ``i`` points at ``angle_min + i·2π/n_beams`` radians from the robot's heading
    (counter-clockwise), like the TurtleBot3's ``/scan`` (``angle_min = 0``: beam 0 looks
    straight ahead). Range noise ``noise``:

    * ``"lds01"`` (default): σ = ``near_sigma`` below ``near_range``, else
      ``fraction``·range. The LDS-01 datasheet gives accuracy ±15 mm (0.12–0.5 m) and ±5 %
      (0.5–3.5 m); pulslam reads these bounds as 2σ, so σ = 7.5 mm and 2.5 %.
    * ``"gaussian"``: constant σ = ``sigma``.
    * ``"none"``: exact ranges.

    Returns beyond ``range_max`` are ``inf`` (no return). Hits closer than ``range_min`` are
    reported as ``below_min``: ``"nan"`` (default: an invalid reading, see
    :class:`pulslam.types.Scan`), ``"inf"`` or ``"-inf"`` (REP 117's "too close").
    """

    n_beams: int = sourced(360, LDS01_DATASHEET, "beams over 360°", ge=1, le=100_000)
    range_min: float = sourced(0.12, LDS01_DATASHEET, "m", ge=0)
    range_max: float = sourced(3.5, LDS01_DATASHEET, "m", gt=0)
    angle_min: float = project_choice(0.0, "angle of beam 0, rad", ge=-math.pi, le=2 * math.pi)
    noise: Literal["lds01", "gaussian", "none"] = "lds01"
    near_sigma: float = sourced(
        0.0075, "LDS-01 datasheet (±15 mm read as 2σ)", "σ below near_range, m (lds01)", ge=0,
    )
    near_range: float = sourced(0.5, LDS01_DATASHEET, "m (lds01)", ge=0)
    fraction: float = sourced(
        0.025, "LDS-01 datasheet (±5 % read as 2σ)", "σ / range beyond near_range (lds01)", ge=0,
    )
    sigma: float = project_choice(0.01, "σ, m (gaussian)", ge=0)
    below_min: Literal["nan", "inf", "-inf"] = "nan"
    faults: LidarFaultConfig = LidarFaultConfig()


class SimConfig(Section):
    """Simulator settings."""

    dt: float = project_choice(0.2, "simulated seconds per step (lidar at 5 Hz)", gt=0)
    robot: RobotConfig = RobotConfig()
    lidar: LidarConfig = LidarConfig()

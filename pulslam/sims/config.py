"""Configuration of the simulator (robot, odometry, lidar, faults, time step).

Owned by ``pulslam.sims``. Defaults model a TurtleBot3 Burger with its LDS-01 lidar; every
default that is a choice (not a datasheet value) is listed in ``docs/paper-choices.md``.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field


class OdometryNoiseConfig(BaseModel):
    """The α1…α4 odometry motion model of Probabilistic Robotics (Thrun et al., table 5.6).

    A motion is decomposed into ``rot1`` (turn towards the displacement), ``trans`` and
    ``rot2``; each is perturbed by zero-mean Gaussian noise of variance
    ``σ²_rot1 = α1·rot1² + α2·trans²``, ``σ²_trans = α3·trans² + α4·(rot1² + rot2²)``,
    ``σ²_rot2 = α1·rot2² + α2·trans²``. Defaults (σ ≈ 2.2 % of each rotation, 2 % of each
    translation) are a well-calibrated TurtleBot3 on a hard floor: over a 2,000-step drive the
    dead-reckoned pose drifts by some tens of centimetres.
    """

    model_config = ConfigDict(extra="forbid")

    alpha1: float = Field(5e-4, ge=0, description="rotation noise from rotation, rad²/rad²")
    alpha2: float = Field(1e-4, ge=0, description="rotation noise from translation, rad²/m²")
    alpha3: float = Field(4e-4, ge=0, description="translation noise from translation, m²/m²")
    alpha4: float = Field(1e-5, ge=0, description="translation noise from rotation, m²/rad²")
    min_variance: float = Field(
        1e-10, gt=0, description="floor added to the reported covariance's diagonal (keeps it "
        "invertible when the robot stands still)"
    )


class SlipConfig(BaseModel):
    """Wheel-slip bursts (a fault, off by default).

    A burst starts with ``probability`` per step and lasts ``steps`` steps; during it the
    robot moves only ``1 − factor`` of its commanded motion while the wheel encoders still
    report the full commanded motion (wheels spinning on the floor).
    """

    model_config = ConfigDict(extra="forbid")

    probability: float = Field(0.0, ge=0, le=1, description="chance per step that a burst starts")
    steps: int = Field(5, ge=1, description="length of a burst, steps")
    factor: float = Field(0.5, ge=0, le=1, description="fraction of the motion lost while slipping")


class RobotConfig(BaseModel):
    """TurtleBot3-Burger-like differential drive robot."""

    model_config = ConfigDict(extra="forbid")

    radius: float = Field(0.105, gt=0, description="footprint radius, m")
    max_linear_speed: float = Field(
        0.22, gt=0, description="|v| limit, m/s (TurtleBot3 Burger); commands are clipped"
    )
    max_angular_speed: float = Field(
        2.84, gt=0, description="|ω| limit, rad/s (TurtleBot3 Burger); commands are clipped"
    )
    collision_tolerance: float = Field(
        1e-3, gt=0, description="precision of the stopping point on contact, m"
    )
    odometry: OdometryNoiseConfig = OdometryNoiseConfig()
    slip: SlipConfig = SlipConfig()


class LidarFaultConfig(BaseModel):
    """Lidar faults for robustness tests (all off by default)."""

    model_config = ConfigDict(extra="forbid")

    beam_dropout: float = Field(0.0, ge=0, le=1, description="chance per beam of no return")
    sector_probability: float = Field(
        0.0, ge=0, le=1, description="chance per scan that a whole sector returns nothing"
    )
    sector_width: float = Field(
        math.pi / 2, gt=0, le=2 * math.pi, description="width of a dropped sector, rad"
    )
    freeze_probability: float = Field(
        0.0, ge=0, le=1, description="chance per step that the lidar freezes (repeats a scan)"
    )
    freeze_steps: int = Field(10, ge=1, description="length of a freeze, steps")


class LidarConfig(BaseModel):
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

    model_config = ConfigDict(extra="forbid")

    n_beams: int = Field(
        360, ge=1, le=100_000, description="beams over 360°",
        json_schema_extra={"source": "LDS-01 lidar datasheet"},
    )
    range_min: float = Field(
        0.12, ge=0, description="m",
        json_schema_extra={"source": "LDS-01 lidar datasheet"},
    )
    range_max: float = Field(
        3.5, gt=0, description="m",
        json_schema_extra={"source": "LDS-01 lidar datasheet"},
    )
    angle_min: float = Field(0.0, ge=-math.pi, le=2 * math.pi, description="angle of beam 0, rad")
    noise: Literal["lds01", "gaussian", "none"] = "lds01"
    near_sigma: float = Field(
        0.0075, ge=0, description="σ below near_range, m (lds01)",
        json_schema_extra={"source": "LDS-01 datasheet (±15 mm read as 2σ)"},
    )
    near_range: float = Field(
        0.5, ge=0, description="m (lds01)",
        json_schema_extra={"source": "LDS-01 lidar datasheet"},
    )
    fraction: float = Field(
        0.025, ge=0, description="σ / range beyond near_range (lds01)",
        json_schema_extra={"source": "LDS-01 datasheet (±5 % read as 2σ)"},
    )
    sigma: float = Field(0.01, ge=0, description="σ, m (gaussian)")
    below_min: Literal["nan", "inf", "-inf"] = "nan"
    faults: LidarFaultConfig = LidarFaultConfig()


class SimConfig(BaseModel):
    """Simulator settings."""

    model_config = ConfigDict(extra="forbid")

    dt: float = Field(0.2, gt=0, description="simulated seconds per step (lidar at 5 Hz)")
    robot: RobotConfig = RobotConfig()
    lidar: LidarConfig = LidarConfig()

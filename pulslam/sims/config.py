"""Configuration of the simulator (robot, lidar, time step). Owned by ``pulslam.sims``."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class RobotConfig(BaseModel):
    """TurtleBot3-Burger-like differential drive robot."""

    model_config = ConfigDict(extra="forbid")

    radius: float = Field(0.105, gt=0, description="footprint radius, m")


class LidarConfig(BaseModel):
    """LDS-01-like 360° lidar."""

    model_config = ConfigDict(extra="forbid")

    n_beams: int = Field(360, ge=1, description="beams over the field of view")
    range_min: float = Field(0.12, ge=0, description="m")
    range_max: float = Field(3.5, gt=0, description="m")


class SimConfig(BaseModel):
    """Simulator settings."""

    model_config = ConfigDict(extra="forbid")

    dt: float = Field(0.2, gt=0, description="simulated seconds per step (lidar at 5 Hz)")
    robot: RobotConfig = RobotConfig()
    lidar: LidarConfig = LidarConfig()

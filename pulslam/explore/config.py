"""Configuration of the exploration baselines. Owned by ``pulslam.explore``."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class PlannerConfig(BaseModel):
    """Costmap, A* and path following shared by the planners."""

    model_config = ConfigDict(extra="forbid")

    max_linear_speed: float = Field(0.2, gt=0, description="m/s, the RL agent's speed")
    max_angular_speed: float = Field(1.0, gt=0, description="rad/s (Burger's limit is 2.84)")


class ExploreConfig(BaseModel):
    """All exploration-method settings."""

    model_config = ConfigDict(extra="forbid")

    planner: PlannerConfig = PlannerConfig()

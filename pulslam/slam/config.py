"""Configuration of the SLAM stack. Owned by ``pulslam.slam``."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class GridConfig(BaseModel):
    """Occupancy grid mapping."""

    model_config = ConfigDict(extra="forbid")

    resolution: float = Field(0.05, gt=0, description="m per cell")


class SlamConfig(BaseModel):
    """SLAM backend settings (the backend itself is chosen by name)."""

    model_config = ConfigDict(extra="forbid")

    grid: GridConfig = GridConfig()

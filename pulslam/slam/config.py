"""Configuration of the SLAM stack. Owned by ``pulslam.slam``."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator


class GridConfig(BaseModel):
    """Occupancy grid mapping (log-odds, see :class:`pulslam.slam.grid.OccupancyGrid`).

    The paper does not give its mapper's parameters; the log-odds defaults are those of
    common ROS mappers (hit p = 0.70, miss p = 0.40, clamped to p ∈ [0.12, 0.97]); see
    ``docs/paper-choices.md``.
    """

    model_config = ConfigDict(extra="forbid")

    resolution: float = Field(0.05, gt=0, description="m per cell")
    l_free: float = Field(-0.4, lt=0, description="log-odds added to a cell a beam crosses")
    l_occ: float = Field(0.85, gt=0, description="log-odds added to the cell a beam ends in")
    l_min: float = Field(-2.0, lt=0, description="lower clamp of a cell's log-odds")
    l_max: float = Field(3.5, gt=0, description="upper clamp of a cell's log-odds")
    initial_size: float = Field(
        20.0, gt=0, description="side of the square grid made at reset, centred on the pose, m"
    )
    grow: bool = Field(True, description="enlarge the grid when a scan reaches beyond it")
    grow_margin: float = Field(
        2.0, ge=0, description="extra border added beyond a scan's extent when growing, m"
    )
    max_range: float | None = Field(
        None,
        gt=0,
        description="returns beyond this (and no-returns) only clear free space up to it, m; "
        "None = the scan's range_max",
    )

    @model_validator(mode="after")
    def _clamps_hold_updates(self) -> GridConfig:
        if self.l_min > self.l_free or self.l_max < self.l_occ:
            raise ValueError(
                f"clamps must contain one update: need l_min ≤ l_free and l_occ ≤ l_max, got "
                f"l_min={self.l_min}, l_free={self.l_free}, l_occ={self.l_occ}, l_max={self.l_max}"
            )
        return self


class OdometryBackendConfig(BaseModel):
    """Dead reckoning (``odometry`` backend); also the initial pose uncertainty at reset."""

    model_config = ConfigDict(extra="forbid")

    initial_sigma_xy: float = Field(1e-3, gt=0, description="σ of x and y at reset, m")
    initial_sigma_theta: float = Field(1e-3, gt=0, description="σ of θ at reset, rad")
    invalid_inflation: float = Field(
        10.0,
        ge=1,
        description="an odometry increment with NaN/non-PD covariance is replaced by a zero "
        "motion with this many times the last valid covariance",
    )


class OracleBackendConfig(BaseModel):
    """The ``oracle`` backend: the simulator's true pose with a reported covariance."""

    model_config = ConfigDict(extra="forbid")

    covariance: Literal["constant", "odometry"] = Field(
        "constant",
        description="'constant': a fixed diagonal (D-optimality constant); 'odometry': the "
        "first-order dead-reckoning covariance of the odometry received so far",
    )
    sigma_xy: float = Field(0.01, gt=0, description="σ of x and y of the constant covariance, m")
    sigma_theta: float = Field(0.01, gt=0, description="σ of θ of the constant covariance, rad")


class SlamConfig(BaseModel):
    """SLAM backend settings (the backend itself is chosen by name)."""

    model_config = ConfigDict(extra="forbid")

    grid: GridConfig = GridConfig()
    odometry: OdometryBackendConfig = OdometryBackendConfig()
    oracle: OracleBackendConfig = OracleBackendConfig()

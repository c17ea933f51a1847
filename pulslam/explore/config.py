"""Configuration of the exploration baselines. Owned by ``pulslam.explore``.

Defaults follow the ROS packages the baselines reproduce (see ``docs/exploration.md``).
explore_lite: ``potential_scale`` 3.0 as its shipped ``explore.launch`` sets it (its README's
1e-3 makes the robot ping-pong between the two largest frontiers), ``gain_scale`` 1.0,
``progress_timeout`` 30 s, ``planner_frequency`` 1 Hz, ``min_frontier_size`` 0.5 m.
rrt_exploration: local ``eta`` 1 m, global ``Geta`` 15 m, mean-shift bandwidth 0.3 m,
``info_radius`` 1 m, ``info_multiplier`` 3, ``hysteresis_radius`` 3 m, ``hysteresis_gain`` 2,
detector rate 100 Hz.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class PlannerConfig(BaseModel):
    """Costmap, A* and path following shared by the planners."""

    model_config = ConfigDict(extra="forbid")

    max_linear_speed: float = Field(
        0.2, gt=0, description="m/s, the RL agent's speed",
        json_schema_extra={"source": "paper (Action Space: the agent's speed)"},
    )
    max_angular_speed: float = Field(1.0, gt=0, description="rad/s (Burger's limit is 2.84)")
    robot_radius: float = Field(0.105, gt=0, description="m, TurtleBot3 Burger footprint")
    inflation_margin: float = Field(
        0.08, ge=0, description="m added to the robot radius for the lethal inflation"
    )
    cost_weight: float = Field(3.0, ge=0, description="w of the cost 1 + w·exp(−k(d − r))")
    cost_decay: float = Field(5.0, gt=0, description="k of the decaying inflation cost, 1/m")
    unknown_traversable: bool = Field(False, description="let plans cross unknown cells")
    replan_period: float = Field(1.0, gt=0, description="s of simulated time (1 Hz)")
    lookahead: float = Field(0.35, gt=0, description="pure-pursuit look-ahead, m")
    goal_tolerance: float = Field(0.15, gt=0, description="goal reached within this, m")
    rotate_threshold: float = Field(
        0.8, gt=0, description="rad of heading error above which the robot turns in place"
    )
    start_escape_radius: float = Field(
        0.5, gt=0, description="m searched for a traversable cell when the robot's is not"
    )
    stall_timeout: float = Field(
        15.0, gt=0, description="s without moving stall_distance before the goal is dropped"
    )
    stall_distance: float = Field(0.15, gt=0, description="m, see stall_timeout")
    scan_stop_distance: float = Field(
        0.05, ge=0, description="m of clearance (beyond the radius) the lidar must see ahead"
    )


class FrontierConfig(BaseModel):
    """Wavefront frontier detection + explore_lite-style goal choice."""

    model_config = ConfigDict(extra="forbid")

    potential_scale: float = Field(
        3.0, ge=0, description="explore_lite potential_scale (explore.launch; README: 1e-3)"
    )
    gain_scale: float = Field(
        1.0, ge=0, description="explore_lite gain_scale",
        json_schema_extra={"source": "ROS explore_lite default"},
    )
    min_frontier_size: float = Field(
        0.5, ge=0, description="m (cells × resolution)",
        json_schema_extra={"source": "ROS explore_lite default"},
    )
    progress_timeout: float = Field(
        30.0, gt=0, description="s without getting closer before a goal is blacklisted"
    )
    progress_epsilon: float = Field(0.05, ge=0, description="m of path distance that counts")
    blacklist_radius: float = Field(
        0.25, ge=0, description="m: frontiers whose goal lies this near a blacklisted one"
    )
    goal_search_radius: float = Field(
        0.6, gt=0, description="m around a frontier searched for a reachable goal cell"
    )
    same_goal_radius: float = Field(
        0.5, gt=0, description="m: a new goal this near the previous one keeps its timer"
    )


class RRTConfig(BaseModel):
    """Multiple-RRT frontier detection (Umari & Mukhopadhyay 2017) + revenue assignment."""

    model_config = ConfigDict(extra="forbid")

    eta: float = Field(
        1.0, gt=0, description="local tree growth step, m",
        json_schema_extra={"source": "ROS rrt_exploration default"},
    )
    global_eta: float = Field(
        15.0, gt=0, description="global tree growth step (Geta), m",
        json_schema_extra={"source": "ROS rrt_exploration default"},
    )
    rate: float = Field(
        100.0, gt=0, description="iterations per simulated second per tree",
        json_schema_extra={"source": "ROS rrt_exploration default"},
    )
    bandwidth: float = Field(
        0.3, gt=0, description="mean-shift bandwidth, m",
        json_schema_extra={"source": "ROS rrt_exploration default"},
    )
    info_radius: float = Field(
        1.0, gt=0, description="information-gain radius, m",
        json_schema_extra={"source": "ROS rrt_exploration default"},
    )
    info_multiplier: float = Field(
        3.0, ge=0, description="revenue = k·gain − distance",
        json_schema_extra={"source": "ROS rrt_exploration default"},
    )
    info_threshold: float = Field(
        0.2, ge=0, description="m² of unknown within info_radius below which a point is dropped"
    )
    hysteresis_radius: float = Field(
        3.0, ge=0, description="m",
        json_schema_extra={"source": "ROS rrt_exploration default"},
    )
    hysteresis_gain: float = Field(
        2.0, ge=1, description="gain multiplier within the radius",
        json_schema_extra={"source": "ROS rrt_exploration default"},
    )
    finish_after: float = Field(
        15.0, gt=0, description="s with no surviving frontier point before finishing"
    )
    max_global_nodes: int = Field(20000, ge=100, description="cap on the global tree size")
    goal_search_radius: float = Field(
        1.0, gt=0, description="m around a point searched for a reachable goal cell"
    )
    progress_timeout: float = Field(
        30.0, gt=0, description="s without getting closer before a target is blacklisted"
    )
    blacklist_radius: float = Field(0.3, ge=0, description="m around a blacklisted target")


class ExploreConfig(BaseModel):
    """All exploration-method settings."""

    model_config = ConfigDict(extra="forbid")

    planner: PlannerConfig = PlannerConfig()
    frontier: FrontierConfig = FrontierConfig()
    rrt: RRTConfig = RRTConfig()

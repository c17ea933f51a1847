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

from pulslam.config_fields import Section, project_choice, sourced

EXPLORE_LITE = "ROS explore_lite default"
RRT_EXPLORATION = "ROS rrt_exploration default"


class PlannerConfig(Section):
    """Costmap, A* and path following shared by the planners."""

    max_linear_speed: float = sourced(
        0.2, "paper (Action Space: the agent's speed)", "m/s, the RL agent's speed", gt=0,
    )
    max_angular_speed: float = project_choice(1.0, "rad/s (Burger's limit is 2.84)", gt=0)
    robot_radius: float = sourced(
        0.105, "TurtleBot3 Burger datasheet", "m, TurtleBot3 Burger footprint", gt=0,
    )
    inflation_margin: float = project_choice(
        0.08, "m added to the robot radius for the lethal inflation", ge=0,
    )
    cost_weight: float = project_choice(3.0, "w of the cost 1 + w·exp(−k(d − r))", ge=0)
    cost_decay: float = project_choice(5.0, "k of the decaying inflation cost, 1/m", gt=0)
    unknown_traversable: bool = project_choice(False, "let plans cross unknown cells")
    replan_period: float = project_choice(1.0, "s of simulated time (1 Hz)", gt=0)
    lookahead: float = project_choice(0.35, "pure-pursuit look-ahead, m", gt=0)
    goal_tolerance: float = project_choice(0.15, "goal reached within this, m", gt=0)
    rotate_threshold: float = project_choice(
        0.8, "rad of heading error above which the robot turns in place", gt=0,
    )
    start_escape_radius: float = project_choice(
        0.5, "m searched for a traversable cell when the robot's is not", gt=0,
    )
    stall_timeout: float = project_choice(
        15.0, "s without moving stall_distance before the goal is dropped", gt=0,
    )
    stall_distance: float = project_choice(0.15, "m, see stall_timeout", gt=0)
    scan_stop_distance: float = project_choice(
        0.05, "m of clearance (beyond the radius) the lidar must see ahead", ge=0,
    )


class FrontierConfig(Section):
    """Wavefront frontier detection + explore_lite-style goal choice."""

    potential_scale: float = sourced(
        3.0, "ROS explore_lite (explore.launch)",
        "explore_lite potential_scale (explore.launch; README: 1e-3)",
        ge=0,
    )
    gain_scale: float = sourced(1.0, EXPLORE_LITE, "explore_lite gain_scale", ge=0)
    min_frontier_size: float = sourced(0.5, EXPLORE_LITE, "m (cells × resolution)", ge=0)
    progress_timeout: float = project_choice(
        30.0, "s without getting closer before a goal is blacklisted", gt=0,
    )
    progress_epsilon: float = project_choice(0.05, "m of path distance that counts", ge=0)
    blacklist_radius: float = project_choice(
        0.25, "m: frontiers whose goal lies this near a blacklisted one", ge=0,
    )
    goal_search_radius: float = project_choice(
        0.6, "m around a frontier searched for a reachable goal cell", gt=0,
    )
    same_goal_radius: float = project_choice(
        0.5, "m: a new goal this near the previous one keeps its timer", gt=0,
    )


class RRTConfig(Section):
    """Multiple-RRT frontier detection (Umari & Mukhopadhyay 2017) + revenue assignment."""

    eta: float = sourced(1.0, RRT_EXPLORATION, "local tree growth step, m", gt=0)
    global_eta: float = sourced(15.0, RRT_EXPLORATION, "global tree growth step (Geta), m", gt=0)
    rate: float = sourced(100.0, RRT_EXPLORATION, "iterations per simulated second per tree", gt=0)
    bandwidth: float = sourced(0.3, RRT_EXPLORATION, "mean-shift bandwidth, m", gt=0)
    info_radius: float = sourced(1.0, RRT_EXPLORATION, "information-gain radius, m", gt=0)
    info_multiplier: float = sourced(3.0, RRT_EXPLORATION, "revenue = k·gain − distance", ge=0)
    info_threshold: float = project_choice(
        0.2, "m² of unknown within info_radius below which a point is dropped", ge=0,
    )
    hysteresis_radius: float = sourced(3.0, RRT_EXPLORATION, "m", ge=0)
    hysteresis_gain: float = sourced(
        2.0, RRT_EXPLORATION, "gain multiplier within the radius", ge=1,
    )
    finish_after: float = project_choice(
        15.0, "s with no surviving frontier point before finishing", gt=0,
    )
    max_global_nodes: int = project_choice(20000, "cap on the global tree size", ge=100)
    goal_search_radius: float = project_choice(
        1.0, "m around a point searched for a reachable goal cell", gt=0,
    )
    progress_timeout: float = project_choice(
        30.0, "s without getting closer before a target is blacklisted", gt=0,
    )
    blacklist_radius: float = project_choice(0.3, "m around a blacklisted target", ge=0)


class ExploreConfig(Section):
    """All exploration-method settings."""

    planner: PlannerConfig = PlannerConfig()
    frontier: FrontierConfig = FrontierConfig()
    rrt: RRTConfig = RRTConfig()

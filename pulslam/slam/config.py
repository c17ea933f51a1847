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
    max_cells: int = Field(
        25_000_000, ge=1, description="growth beyond this many cells is refused (memory guard)"
    )

    @model_validator(mode="after")
    def _clamps_hold_updates(self) -> GridConfig:
        if self.l_min > self.l_free or self.l_max < self.l_occ:
            raise ValueError(
                f"clamps must contain one update: need l_min ≤ l_free and l_occ ≤ l_max, got "
                f"l_min={self.l_min}, l_free={self.l_free}, l_occ={self.l_occ}, l_max={self.l_max}"
            )
        return self

    @model_validator(mode="after")
    def _first_grid_fits(self) -> GridConfig:
        # max_cells bounds growth; the grid made at reset must respect it too.
        side = self.initial_size / self.resolution  # cells per side (inf when it overflows)
        if side > self.max_cells**0.5:
            cells = side * side if side < 1e150 else float("inf")
            raise ValueError(
                f"initial_size {self.initial_size:g} m at resolution {self.resolution:g} m makes "
                f"{cells:.3g} cells, over max_cells = {self.max_cells}; use a coarser "
                "resolution or a smaller initial_size"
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


class MatcherConfig(BaseModel):
    """Scan matcher (``kiss_icp`` by default; ``open3d`` needs the ``pulslam[open3d]`` extra).

    The matcher aligns a scan (2D points lifted to z = 0) to a target point set with KISS-ICP's
    robust point-to-point ICP, then refines the planar pose with a few point-to-line
    Gauss–Newton steps whose Hessian, scaled by the residual variance, is the covariance.
    """

    model_config = ConfigDict(extra="forbid")

    kind: Literal["kiss_icp", "open3d"] = Field("kiss_icp", description="matcher implementation")
    voxel_size: float = Field(0.1, gt=0, description="KISS-ICP voxel size, m (DESIGN: 0.4 ms)")
    coarse_voxel: float = Field(
        1.0, ge=0, description="a keyframe match whose odometry guess may move the scan's "
        "points (3σ at their median range) by more than voxel_size first aligns on a map of "
        "voxels this large (m; 0 = never) and keeps its heading: KISS-ICP pairs a point only "
        "with the 27 voxels around it, so a heading 0.03 rad off, which moves a point 10 m "
        "away by 0.3 m, finds no pairs where they matter and stays where it started "
        "(docs/slam.md, 'The coarse first alignment as the default')",
    )
    coarse_heading_sigmas: float = Field(
        3.0, gt=0, description="the coarse alignment's heading is kept only within this many "
        "σθ of the guess's (σθ from the guess covariance that asked for it); farther, it is "
        "taken for an aliased fit on the coarse voxels and the fine alignment starts from the "
        "guess",
    )
    min_range: float = Field(0.0, ge=0, description="returns closer than this are ignored, m")
    max_range: float = Field(30.0, gt=0, description="returns farther than this are ignored, m")
    max_iterations: int = Field(50, ge=1, description="KISS-ICP iterations (in chunks of 5)")
    convergence: float = Field(1e-4, gt=0, description="KISS-ICP convergence criterion")
    chunk_tolerance: float = Field(
        1e-4, gt=0, description="stop KISS-ICP once 5 iterations move the pose less, m / rad"
    )
    max_correspondence: float = Field(
        0.5, gt=0, description="largest point distance accepted as a correspondence, m"
    )
    visible_faces: bool = Field(
        True, description="a scan point corresponds only to target points whose surface faces "
        "its sensor (normals point to the side each scan saw): the far face of a thin wall "
        "seen from its other side is not a match",
    )
    visibility_cosine: float = Field(
        -0.1, ge=-1, le=1, description="a target point faces the sensor when the cosine between "
        "its normal and the direction to the sensor exceeds this (slightly negative: grazing "
        "surfaces and a guess a little off still count)",
    )
    kernel: float = Field(0.1, gt=0, description="Geman–McClure kernel scale of KISS-ICP, m")
    refine_iterations: int = Field(
        0, ge=0, description="point-to-line Gauss–Newton steps after KISS-ICP (0 = none)"
    )
    inlier_distance: float = Field(
        0.1, gt=0, description="point-to-line residual counted as an inlier, m"
    )
    min_points: int = Field(20, ge=3, description="fewer valid returns = scan unusable")
    min_fitness: float = Field(
        0.3, ge=0, le=1, description="inlier fraction below which a match has diverged"
    )
    max_rmse: float = Field(0.15, gt=0, description="inlier RMSE above which a match diverged, m")
    min_sigma_xy: float = Field(0.005, gt=0, description="floor of the match std in x, y, m")
    min_sigma_theta: float = Field(
        0.002, gt=0, description="floor of the match std in heading, rad"
    )
    max_sigma: float = Field(
        10.0, gt=0, description="cap of any match std (degenerate directions), m or rad"
    )
    covariance_scale: float = Field(
        4.0, gt=0, description="factor on the Hessian covariance (neighbouring residuals correlate)"
    )
    range_sigma_floor: float = Field(
        0.01, ge=0, description="range noise σ(r) = √(floor² + (fraction·r)²): floor, m"
    )
    range_sigma_fraction: float = Field(
        0.01, ge=0, description="range noise fraction of r (weights far returns down)"
    )
    normal_neighbours: int = Field(6, ge=3, description="neighbours of a target normal (PCA)")
    normal_radius: float = Field(0.3, gt=0, description="neighbourhood radius of a normal, m")


class PoseGraphConfig(BaseModel):
    """Keyframing and the GTSAM iSAM2 pose graph."""

    model_config = ConfigDict(extra="forbid")

    keyframe_distance: float = Field(0.25, gt=0, description="travel that makes a keyframe, m")
    keyframe_rotation: float = Field(0.35, gt=0, description="turn that makes a keyframe, rad")
    prior_sigma_xy: float = Field(1e-3, gt=0, description="std of the prior on the first pose, m")
    prior_sigma_theta: float = Field(
        1e-3, gt=0, description="std of the prior on the first pose, rad"
    )
    use_odometry_factor: bool = Field(
        True, description="add the wheel-odometry between factor beside the scan-match factor"
    )
    submap_keyframes: int = Field(
        3, ge=1, description="recent keyframes whose scans form the matching target"
    )
    extra_match_keyframes: int = Field(
        0, ge=0, description="older keyframes a new keyframe is also matched to, one factor each"
    )
    max_odometry_mahalanobis: float = Field(
        30.0,
        gt=0,
        description="match rejected when its squared Mahalanobis distance to the "
        "odometry prediction exceeds this (odometry covariance)",
    )
    overrule_sigma_xy: float = Field(
        0.02, gt=0, description="a match beyond the odometry gate is still used (and the odometry "
        "factor left out) when its std is below this in every direction, m, and ...",
    )
    overrule_sigma_theta: float = Field(
        0.01, gt=0, description="... below this in heading, rad (wheel slip: the encoders "
        "report motion the robot did not make)",
    )
    retry_sigmas: float = Field(
        3.0, ge=0, description="a keyframe match that failed or fell outside the odometry gate "
        "is tried once more from the best pose of a correlative search over ± this many σ of "
        "the odometry prediction (at most retry_max_xy / retry_max_theta); 0 = no retry",
    )
    retry_max_xy: float = Field(0.5, gt=0, description="largest half-width of that search, m")
    retry_max_theta: float = Field(
        0.5, gt=0, description="largest heading half-width of that search, rad"
    )
    poor_fit_min_fitness: float = Field(
        0.15, ge=0, le=1, description="a keyframe match whose inlier fraction is below the "
        "matcher's min_fitness but at least this (0 = never) is still used when it agrees with "
        "the odometry prediction (within max_odometry_mahalanobis), never overrules it, and "
        "enters with its covariance × (min_fitness / fitness)²: in a crowded hall a third of the "
        "points may have no partner while the walls still fix the pose",
    )
    overrule_keeps_disagreement: bool = Field(
        False, description="a match that overrules the odometry enters with Σ + ¼ d dᵀ (d = match "
        "− odometry prediction: either may have erred): a consistent covariance when the match "
        "was aliased, at some accuracy when the odometry slipped (docs/slam.md, NEES)",
    )
    degraded_inflation: float = Field(
        4.0, ge=1, description="factor on the odometry covariance when a keyframe has no match"
    )
    relinearize_threshold: float = Field(0.01, gt=0, description="iSAM2 relinearisation threshold")
    relinearize_skip: int = Field(1, ge=1, description="iSAM2 relinearise every n updates")
    wildfire_threshold: float = Field(
        0.001, gt=0,
        description="iSAM2 back-substitution stops where the solution changed by less (GTSAM "
        "default)",
    )
    large_graph_keyframes: int = Field(
        2000, ge=0,
        description="from this many live graph nodes on, iSAM2 uses the large_* thresholds "
        "(0 = never): each relinearisation makes iSAM2 search the whole Bayes tree",
    )
    large_relinearize_threshold: float = Field(
        0.05, gt=0, description="relinearisation threshold of a large graph"
    )
    large_wildfire_threshold: float = Field(
        0.01, gt=0, description="back-substitution (wildfire) threshold of a large graph"
    )
    refresh_threshold: float = Field(
        0.02, gt=0, description="closure correction above which all keyframe poses are copied "
        "from iSAM2 and the trajectory moved (else only recent ones), m",
    )
    full_refresh_every: int = Field(
        100, ge=1, description="keyframes between full refreshes after small closures"
    )
    reuse_keyframes: bool = Field(
        True, description="back at an old keyframe, re-anchor on it instead of adding a node"
    )
    reuse_distance: float = Field(0.15, gt=0, description="re-use an old keyframe this near, m")
    reuse_rotation: float = Field(
        0.3, gt=0, description="re-use an old keyframe this close in heading, rad"
    )
    reuse_max_correction: float = Field(
        0.05, gt=0, description="re-use only when the match corrects the prediction less, m"
    )
    reuse_max_rotation: float = Field(
        0.05, gt=0, description="... and a heading correction below this, rad"
    )
    reintegrate_threshold: float = Field(
        0.05, gt=0, description="re-integrate the grid when a closure moves a keyframe this far, m"
    )
    region_rebuild_fraction: float = Field(
        0.5, ge=0, le=1,
        description="re-integrate only the region the moved keyframes' scans reach when it "
        "covers less than this fraction of the grid (else, and at 0, the whole grid)",
    )


class LoopClosureConfig(BaseModel):
    """Loop-closure search among older keyframes and its verification by scan matching."""

    model_config = ConfigDict(extra="forbid")

    enabled: bool = True
    search_radius: float = Field(3.0, gt=0, description="largest Euclidean candidate distance, m")
    mahalanobis_gate: float = Field(
        9.21, gt=0, description="chi-square gate on x, y with the marginal covariance (99 %, 2 dof)"
    )
    min_separation: int = Field(
        25, ge=1, description="candidates are at least this many keyframes older"
    )
    max_candidates: int = Field(1, ge=1, description="candidates verified per keyframe")
    prefer: Literal["oldest", "nearest"] = Field(
        "nearest", description="rank gated candidates oldest first or by Mahalanobis distance"
    )
    map_keyframes: int = Field(
        1, ge=0, description="a candidate's map: its scan and this many neighbours on each side"
    )
    every: int = Field(2, ge=1, description="search at every n-th keyframe")
    closure_spacing: float = Field(
        1.0, ge=0, description="a gated closure enters with k × its covariance, k − 1 the "
        "closures accepted less than this travel before it, m (they share their error)",
    )
    min_fitness: float = Field(0.4, ge=0, le=1, description="inlier fraction to accept a closure")
    max_rmse: float = Field(0.12, gt=0, description="inlier RMSE to accept a closure, m")
    max_correction: float = Field(
        1.0, gt=0, description="largest translation between prediction and match accepted, m"
    )
    innovation_gate: float = Field(
        0.0, ge=0, description="reject a gated or re-use closure whose match disagrees with "
        "the graph's relative pose beyond this chi-square (3 dof) with covariance Σ_relative "
        "+ Σ_closure, and the closures of its run; 0 = off (7.81 = 95 %: docs/slam.md, NEES)",
    )
    robust_kernel: Literal["cauchy", "huber", "none"] = Field(
        "cauchy", description="robust noise model of closure factors"
    )
    kernel_width: float = Field(3.0, gt=0, description="robust kernel width (whitened units)")
    covariance_scale: float = Field(
        4.0, gt=0, description="factor on the matcher's covariance for closure and re-use "
        "matches (other viewpoints, minutes apart: less certain than consecutive scans)",
    )
    window_search: bool = Field(
        True, description="also search a window that grows with the distance travelled since "
        "the last closure (correlative matching), whatever the covariance says",
    )
    window_min_travel: float = Field(
        10.0, ge=0, description="no window search until this far since the last closure, m",
    )
    window_every: int = Field(4, ge=1, description="window search at every n-th keyframe")
    window_expand: float = Field(
        1.0, ge=1.0, description="a window search due by travel whose best pose lies on the "
        "window's border searches again this many times wider (up to window_max; 1 = never; "
        "after a failed gate: window_failed_gate_expand)",
    )
    window_after_failed_gate: bool = Field(
        True, description="also search the window, whatever the travel since the last "
        "closure, at a keyframe whose gated candidates all failed verification, one of them "
        "window_failed_gate_travel or more away through the graph (a closure to a recent "
        "keyframe does not bound the drift to older ones)",
    )
    window_failed_gate_travel: float = Field(
        25.0, ge=0, description="travel through the graph (m) from which a failed gated "
        "candidate makes the window search due (0 = any): 0.5 m, the ICP's correspondence "
        "distance, over window_drift (2 %). Nearer, ICP from the estimate would have found it, "
        "so its failure is a poor view, and a wide search there finds aliases",
    )
    window_failed_gate_expand: float = Field(
        2.0, ge=1.0, description="window_expand of a search made because of a failed gate "
        "(the drift since the candidate may exceed the travel bound)",
    )
    window_extra_max_ambiguity: float = Field(
        0.85, ge=0, le=1, description="such a search, and an expanded one, keeps only a match "
        "whose best rival elsewhere in the window scores below this fraction of it",
    )
    window_max_ambiguity: float = Field(
        0.9, ge=0, le=1, description="any window match whose correction exceeds "
        "window_ambiguity_correction is refused when its best rival elsewhere in the window "
        "(≥ 1 m away) scores above this fraction of it (1 = never): the rival may be the true "
        "place, nearer the prediction",
    )
    window_ambiguity_correction: float = Field(
        1.0, ge=0, description="correction (m, prediction to correlative best) above which "
        "window_max_ambiguity applies (0 = every window match; the rivals lie ≥ 1 m from the "
        "best, so a smaller correction is nearer the prediction than any rival)",
    )
    axial_closures: bool = Field(
        False, description="a window or place match refused as ambiguous enters when every "
        "good rival lies on one line through it (a corridor: the scan fixes heading and "
        "offset across it, not the place along it), with its covariance along that line "
        "widened by axial_sigma; False = refused",
    )
    axial_sigma: float = Field(
        50.0, gt=0, description="std added along an axial closure's axis, m: large, as the "
        "match does not tell the place along it",
    )
    window_drift: float = Field(
        0.02, ge=0, description="window half-width grows by this fraction of the travel "
        "between candidate and keyframe through the graph, m/m",
    )
    window_base: float = Field(1.0, ge=0, description="window half-width at zero travel, m")
    window_sigmas: float = Field(
        0.0, ge=0, description="the window is at least this many σ of the candidate's and the "
        "current keyframe's marginals (the sum of their std, x-y and heading; x-y capped at "
        "window_max): the travel rule is a floor, and where the graph knows the drift grew "
        "faster the window follows it (0 = the travel rule only)",
    )
    window_max: float = Field(
        10.0, gt=0, description="keyframes whose window would be wider are not searched, m"
    )
    gate_window_max: float = Field(
        3.0, gt=0, description="the gated search (ICP from the estimate) skips keyframes whose "
        "window would be wider, m: beyond it a corridor's next door can match as well",
    )
    window_theta_base: float = Field(
        0.1, ge=0, description="heading half-width of the window at zero travel, rad"
    )
    window_theta_drift: float = Field(
        0.001, ge=0, description="heading half-width growth per metre travelled, rad/m"
    )
    window_theta_max: float = Field(0.35, gt=0, description="largest heading half-width, rad")
    window_map_keyframes: int = Field(
        3, ge=0, description="a window candidate's map: its scan and this many on each side"
    )
    window_min_score: float = Field(
        0.55, ge=0, le=1, description="correlative score (mean likelihood) a match needs"
    )
    window_confirm_distance: float = Field(
        0.3, gt=0, description="two window matches confirm each other when the corrections "
        "they imply agree this well, m (a single one is never trusted)",
    )
    window_confirm_rotation: float = Field(
        0.05, gt=0, description="... and in heading, rad"
    )
    window_confirm_keyframes: int = Field(
        12, ge=1, description="a window match waits this many keyframes for its confirmation"
    )
    place_recognition: bool = Field(
        True, description="also search every old keyframe beyond the gate's reach by a place "
        "descriptor (2-D Scan Context of the local map), whatever the estimate says",
    )
    place_radius: float = Field(10.0, gt=0, description="outer radius of the descriptor, m")
    place_rings: int = Field(20, ge=1, description="rings of the descriptor's polar grid")
    place_sectors: int = Field(60, ge=4, description="sectors of the descriptor's polar grid")
    place_map_keyframes: int = Field(
        10, ge=0, description="the descriptor's local map: the keyframe's scan and this many "
        "keyframes before it",
    )
    place_candidates: int = Field(
        5, ge=1, description="nearest ring keys compared by the full descriptor"
    )
    place_max_distance: float = Field(
        0.35, gt=0, le=1, description="largest descriptor distance verified (cosine, 0-1)"
    )
    place_window: float = Field(
        2.0, gt=0, description="translation half-width of the correlative search around the "
        "descriptor's hypothesis (same place, its yaw), m",
    )
    place_window_theta: float = Field(
        0.15, gt=0, description="heading half-width of that search, rad"
    )
    place_max_drift: float = Field(
        0.1, ge=0, description="a place closure may correct the estimate by at most "
        "window_base + this fraction of the travel between its keyframes, m/m",
    )
    place_heading_sigmas: float = Field(
        4.0, ge=0, description="a place closure may turn the estimate by at most this many "
        "(σθ_j + σθ_c), the heading std of its two keyframes' marginals (a bound on their "
        "relative heading's std), or place_heading_floor if larger; 0 = no bound. A corridor "
        "looks the same turned by π, a junction by π/2: the descriptor cannot tell them, the "
        "heading, fixed by scan matching at every keyframe, can",
    )
    place_heading_floor: float = Field(
        0.1, ge=0, description="the smallest heading bound of a place closure, rad",
    )
    place_max_ambiguity: float = Field(
        0.9, ge=0, le=1, description="a place match is refused when the best pose of its "
        "correlative search elsewhere (≥ 1 m away) scores above this fraction of it (1 = never): "
        "in a long corridor every door looks alike",
    )
    consistency_window: bool = Field(
        False, description="window-search matches too wait for a consistent group (else a "
        "pair of agreeing matches enters)",
    )
    consistency_chi2: float = Field(
        11.34, gt=0, description="two closures are consistent when their cycle with the "
        "keyframe chain is within this chi-square (99 %, 3 dof)",
    )
    consistency_sigma: float = Field(
        0.1, ge=0, description="translation sigma of a cycle of two closures besides the "
        "chain drift, m (closure matches of other viewpoints err by decimetres)",
    )
    consistency_drift: float = Field(
        0.02, ge=0, description="translation sigma of a chain per metre driven, m/m"
    )
    consistency_min_group: int = Field(
        2, ge=1, description="mutually consistent closures a group needs to enter the graph "
        "(2 with consistency_informative: each pair then is evidence; the plain test wants 3)"
    )
    consistency_min_span: float = Field(
        2.0, ge=0, description="travel the current keyframes of a group must span, m"
    )
    consistency_dominance: float = Field(
        2.0, ge=1, description="a group must be this many times larger than the largest "
        "group of the closures that contradict it",
    )
    consistency_horizon: float = Field(
        100.0, gt=0, description="closures wait for their group this far of travel, m"
    )
    consistency_retrace_slack: float = Field(
        0.0, ge=0, description="with a value > 0, two closures of a group support each other "
        "only when they retrace one stretch: their old keyframes at most this many metres of "
        "travel farther apart than their current ones (a local loop does not confirm a place "
        "match 700 m back; 0 = off)",
    )
    consistency_informative: bool = Field(
        True, description="two consistent closures support each other only when their "
        "test has power: one of them, replaced by no correction, would fail it with the "
        "other (over a long chain the test admits anything)",
    )


class SlamConfig(BaseModel):
    """SLAM backend settings (the backend itself is chosen by name)."""

    model_config = ConfigDict(extra="forbid")

    grid: GridConfig = GridConfig()
    matcher: MatcherConfig = MatcherConfig()
    pose_graph: PoseGraphConfig = PoseGraphConfig()
    loop_closure: LoopClosureConfig = LoopClosureConfig()
    odometry: OdometryBackendConfig = OdometryBackendConfig()
    oracle: OracleBackendConfig = OracleBackendConfig()

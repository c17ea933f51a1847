sim:
  dt: 0.2
  robot:
    radius: 0.105
    max_linear_speed: 0.22
    max_angular_speed: 2.84
    collision_tolerance: 0.001
    odometry:
      alpha1: 0.0005
      alpha2: 0.0001
      alpha3: 0.0004
      alpha4: 1.0e-05
      min_variance: 1.0e-10
    slip:
      probability: 0.0
      steps: 5
      factor: 0.5
  lidar:
    n_beams: 360
    range_min: 0.12
    range_max: 3.5
    angle_min: 0.0
    noise: lds01
    near_sigma: 0.0075
    near_range: 0.5
    fraction: 0.025
    sigma: 0.01
    below_min: nan
    faults:
      beam_dropout: 0.0
      sector_probability: 0.0
      sector_width: 1.5707963267948966
      freeze_probability: 0.0
      freeze_steps: 10
slam:
  grid:
    resolution: 0.05
    l_free: -0.4
    l_occ: 0.85
    l_min: -2.0
    l_max: 3.5
    initial_size: 20.0
    grow: true
    grow_margin: 2.0
    max_range: null
    max_cells: 25000000
  matcher:
    kind: kiss_icp
    voxel_size: 0.1
    min_range: 0.0
    max_range: 30.0
    max_iterations: 50
    convergence: 0.0001
    chunk_tolerance: 0.0001
    max_correspondence: 0.5
    kernel: 0.1
    refine_iterations: 0
    inlier_distance: 0.1
    min_points: 20
    min_fitness: 0.3
    max_rmse: 0.15
    min_sigma_xy: 0.005
    min_sigma_theta: 0.002
    max_sigma: 10.0
    covariance_scale: 4.0
    range_sigma_floor: 0.01
    range_sigma_fraction: 0.01
    normal_neighbours: 6
    normal_radius: 0.3
  pose_graph:
    keyframe_distance: 0.25
    keyframe_rotation: 0.35
    prior_sigma_xy: 0.001
    prior_sigma_theta: 0.001
    use_odometry_factor: true
    submap_keyframes: 3
    extra_match_keyframes: 0
    max_odometry_mahalanobis: 30.0
    degraded_inflation: 4.0
    relinearize_threshold: 0.01
    relinearize_skip: 1
    wildfire_threshold: 0.001
    large_graph_keyframes: 2000
    large_relinearize_threshold: 0.05
    large_wildfire_threshold: 0.01
    refresh_threshold: 0.02
    full_refresh_every: 100
    reuse_keyframes: true
    reuse_distance: 0.15
    reuse_rotation: 0.3
    reuse_max_correction: 0.05
    reintegrate_threshold: 0.05
    region_rebuild_fraction: 0.5
  loop_closure:
    enabled: true
    search_radius: 3.0
    mahalanobis_gate: 9.21
    min_separation: 25
    max_candidates: 1
    prefer: nearest
    map_keyframes: 1
    every: 2
    min_fitness: 0.4
    max_rmse: 0.12
    max_correction: 1.0
    robust_kernel: cauchy
    kernel_width: 3.0
  odometry:
    initial_sigma_xy: 0.001
    initial_sigma_theta: 0.001
    invalid_inflation: 10.0
  oracle:
    covariance: constant
    sigma_xy: 0.01
    sigma_theta: 0.01
reward:
  kind: pur
  eta: 1.0
  efficiency_threshold: 0.001
  distance_threshold: 0.001
  penalty_weight: 0.1
  idle_reward: 0.001
  terminal_reward: -100.0
  done_first: true
  increment_floor: 0.0
  penalised_terminations:
  - collision
  - lidar_static
lsd:
  enabled: true
  alpha: 0.9995
  omega: 10
  window: 20.0
  window_unit: steps
  beta: 0.05
  increment_floor: 0.05
  motion: now
  rate: window
  scan: observation
env:
  n_beams: 24
  beam_sampling: uniform
  forward_speed: 0.2
  turn_rate: 0.4
  max_episode_steps: 5000
  success_coverage: null
  start: world
  random_start_clearance: 0.4
  coverage_ratio: known
  collision_clearance: 0.0
explore:
  planner:
    max_linear_speed: 0.2
    max_angular_speed: 1.0
    robot_radius: 0.105
    inflation_margin: 0.08
    cost_weight: 3.0
    cost_decay: 5.0
    unknown_traversable: false
    replan_period: 1.0
    lookahead: 0.35
    goal_tolerance: 0.15
    rotate_threshold: 0.8
    start_escape_radius: 0.5
    stall_timeout: 15.0
    stall_distance: 0.15
    scan_stop_distance: 0.05
  frontier:
    potential_scale: 3.0
    gain_scale: 1.0
    min_frontier_size: 0.5
    progress_timeout: 30.0
    progress_epsilon: 0.05
    blacklist_radius: 0.25
    goal_search_radius: 0.6
    same_goal_radius: 0.5
  rrt:
    eta: 1.0
    global_eta: 15.0
    rate: 100.0
    bandwidth: 0.3
    info_radius: 1.0
    info_multiplier: 3.0
    info_threshold: 0.2
    hysteresis_radius: 3.0
    hysteresis_gain: 2.0
    finish_after: 15.0
    max_global_nodes: 20000
    goal_search_radius: 1.0
    progress_timeout: 30.0
    blacklist_radius: 0.3
metrics:
  completeness: observed
train:
  total_timesteps: 350000
  batch_size: 64
  gamma: 0.99
  learning_rate: 0.0003
  learning_rate_schedule: constant
  n_steps: 2048
  rollout: lockstep
  n_epochs: 10
  clip_range: 0.2
  ent_coef: 0.01
  ent_coef_schedule: constant
  ent_coef_final: 0.0
  gae_lambda: 0.95
  vf_coef: 0.5
  max_grad_norm: 0.5
  hidden:
  - 64
  - 64
  checkpoint_every: 10000
  keep_checkpoints: 3
  eval_every: 8192
  eval_episodes: 6
  eval_max_steps: 2000

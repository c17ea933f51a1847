# Overrides of the ablation-warm sweep: the `pul` preset's config (pulslam/presets/pul.yaml)
# with PPO starting from the shipped warm start instead of a warm start of its own. The
# variant of each cell sets the reward kind and whether LSD is on.
env:
  observation: frontier
  actions: extended
  beam_sampling: min
  start: random
  world_episodes: 4
  collision_clearance: 0.03
  shield: true
  guide_lookahead: 0.35
  guide_range: 5.0
reward:
  uncertainty_scale: 0.0005
  penalised_terminations:
  - collision
  - lidar_static
lsd:
  lidar_detector: false
  reference: frontier
  window: 20.0
  window_unit: seconds
  progress_distance: 0.3
explore:
  planner:
    replan_period: 2.0
train:
  pretrain_teacher: guide
  pretrain_steps: 0
  pretrain_epochs: 20
  dagger_rounds: 0
  dagger_steps: 20000
  learning_rate: 0.0001
  ent_coef: 0.001
  eval_every: 20000
  eval_episodes: 2
  eval_max_steps: 2500
  eval_world: generated:all:validation
  checkpoint_every: 20000
  keep_checkpoints: 3
  init_policy: pulslam/policies/pul/pretrained_model.zip

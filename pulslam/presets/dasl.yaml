# The DA-SLAM baseline trained exactly like the shipped `pul` policy (pulslam/policies/dasl):
# the same procedural worlds, observation, actions, warm start and budget, but DA-SLAM's
# reward (eq. 1 without P_t) and no LSD, so Table 2's DA-SLAM row differs from PUL only in
# the reward and the episode end.
description: "DA-SLAM baseline trained like pul: procedural worlds, frontier guide, in-place turns, no LSD"
variant: dasl
policy: dasl
config:
  env:
    observation: frontier       # + bearing / path distance to the nearest reachable frontier
    actions: extended           # + turning in place (the three arcs alone cannot pass doors)
    beam_sampling: min          # thin obstacles between sampled beams are not missed
    start: random               # domain randomisation of the start pose
    world_episodes: 4           # episodes per drawn world (spreads the generation cost)
    collision_clearance: 0.03   # training safety margin, m
    shield: true                # safety layer under the policy: turns in place instead of
                                # driving into a return of the latest scan
    guide_lookahead: 0.35       # the frontier explorer's pure-pursuit look-ahead
    guide_range: 5.0
  reward:
    uncertainty_scale: 0.0005   # f_ref: tanh(f_ref / f(Σ)) spans its range for gtsam's f(Σ)
    penalised_terminations: [collision, lidar_static]
  explore:
    planner:
      replan_period: 2.0        # the guide's replanning period (s)
  train:
    rollout: lockstep        # how the shipped policy was trained
    total_timesteps: 600000
    pretrain_teacher: guide     # imitate a rule on the agent's own observation (imitable)
    pretrain_steps: 60000       # behaviour-cloning warm start
    pretrain_epochs: 20
    dagger_rounds: 4            # then the policy drives and the teacher labels its states
    dagger_steps: 20000
    learning_rate: 0.0001       # fine-tuning the warm start
    ent_coef: 0.001
    eval_every: 100000
    eval_episodes: 4
    eval_max_steps: 2500
    eval_world: "generated:all:validation"
    checkpoint_every: 50000
    keep_checkpoints: 40
run: {world: "generated:all", seed: 0, n_envs: 2, backend: odometry}

# The DA-SLAM baseline trained on env1 with the paper's observation (pulslam/policies/baseline): DA-SLAM reward (eq. 1
# without P_t), no LSD, env1, seed 0. It was trained before several SLAM and frontier
# defaults changed; the settings below are the values it was trained with, so the config
# equals its config.yaml exactly (none of them touch the reward or the agent).
description: "the shipped DA-SLAM baseline: eq. 1 without P_t, no LSD (defaults of its time)"
variant: dasl
policy: baseline
aliases: [baseline]
config:
  train: {rollout: lockstep}
  slam:
    matcher: {max_iterations: 30, refine_iterations: 2, max_rmse: 0.08,
              range_sigma_fraction: 0.025}
    loop_closure: {min_separation: 20, every: 5, max_rmse: 0.07, kernel_width: 1.0}
  explore:
    frontier: {potential_scale: 0.001}
run: {world: env1, seed: 0, n_envs: 2, backend: gtsam}

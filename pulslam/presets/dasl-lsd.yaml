# The shipped ablation policy DA-SLAM + LSD (pulslam/policies/lsd), env1, seed 0: the
# `dasl-lsd` variant exactly (Table 1, SB3 defaults, lsd.alpha 0.9995).
description: "the shipped DA-SLAM + LSD ablation policy"
variant: dasl-lsd
policy: lsd
aliases: [lsd]
config:
  train: {rollout: lockstep}
run: {world: env1, seed: 0, n_envs: 2, backend: gtsam}

# pulslam/policies/full-literal: the earlier PUL policy trained with the paper's literal
# readings (T = 20 s, no noise floors, no entropy bonus), env1, seed 0.
description: "PUL trained with the literal readings (T = 20 s, no floors, entropy 0)"
variant: pul
policy: full-literal
aliases: [full-literal]
config:
  train: {rollout: lockstep, eval_every: 5000}
run: {world: env1, seed: 0, n_envs: 2, backend: gtsam}

# pulslam/policies/full-ent: PUL with the entropy bonus alone, env1, seed 1 (its README
# gives the model selection).
description: "PUL with an entropy bonus of 0.01 (literal LSD readings)"
variant: pul
policy: full-ent
aliases: [full-ent]
config:
  train: {rollout: lockstep, ent_coef: 0.01, eval_every: 5000}
run: {world: env1, seed: 1, n_envs: 2, backend: gtsam}

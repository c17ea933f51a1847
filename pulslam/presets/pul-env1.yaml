# The PUL policy trained on env1 alone with the paper's observation and actions (pulslam/policies/full): PUR reward + LSD, env1, seed 1, best
# greedy evaluation at 311,296 steps. On top of the `pul` variant (Table 1, SB3 defaults,
# lsd.alpha 0.9995): an entropy bonus, LSD's T read as 20 control steps and a 0.05 m² noise
# floor on LSD's map increment (why: pulslam/policies/full/README.md).
description: "the shipped PUL policy: PUR + LSD, entropy 0.01, T = 20 steps, LSD floor 0.05 m²"
variant: pul
policy: full
aliases: [full]
config:
  lsd: {window_unit: steps, increment_floor: 0.05}
  train: {rollout: lockstep, ent_coef: 0.01, eval_every: 8192, eval_episodes: 6}
run: {world: env1, seed: 1, n_envs: 2, backend: gtsam}

# pulslam/policies/full-700k: the full-literal run continued to 700k steps with --resume.
# Training 700k steps from scratch with this preset gives the same config, but not the same
# weights: the shipped run was interrupted at 352,256 steps and resumed, and a resumed run
# is reseeded from (seed, timestep) (docs/training.md).
description: "pul-literal's run continued to 700k steps"
variant: pul
policy: full-700k
aliases: [full-700k]
config:
  train: {rollout: lockstep, total_timesteps: 700000}
run: {world: env1, seed: 0, n_envs: 2, backend: gtsam}

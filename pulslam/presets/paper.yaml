# The paper's method with Table 1's values taken literally, including the similarity
# threshold alpha = 0.98 (the `full` variant raises it to 0.9995, docs/training.md) and
# T = 20 read as seconds. Where the paper is ambiguous, the project's documented readings
# apply (docs/paper-choices.md). No shipped policy was trained with it.
description: "PUR + LSD with every Table 1 value literal (alpha 0.98, T = 20 s)"
variant: pul
config:
  train: {rollout: lockstep}
  lsd: {alpha: 0.98}
run: {world: env1, seed: 0, backend: gtsam}

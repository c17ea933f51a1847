# The paper's ablation ("Ablation Experiment"), with seeds: the three variants trained with
# PPO on the procedural training distribution, three seeds each (one seed per variant cannot
# show an ordering).
#
#   pulslam sweep ablation --out runs/ablation --executor ray
#   pulslam plot-training runs/ablation --group-by variant
#
# Settings not given here are pulslam train's defaults: the variant presets
# (pulslam/configs/ppo.yaml, Table 1: 350,000 steps), the gtsam SLAM backend, greedy
# evaluations every 10,000 steps. Reduce the budget for a quick look with
# --fixed timesteps=20000 (a different spec digest: use a new --out).
name: ablation
description: "baseline / lsd / full × 3 seeds on the procedural training worlds"
fixed:
  world: generated:all   # the procedural training distribution (all families)
  n_envs: 2              # parallel envs per run: one Ray task asks for 2 CPUs
axes:
  variant: [baseline, lsd, full]
  seed: [0, 1, 2]

# The paper's ablation on the procedural distribution, as the shipped `pul` recipe runs it:
# the three variants fine-tuned with PPO from ONE shared warm start (the shipped pul
# policy's pretrained_model.zip: the guide follower cloned + 4 DAgger rounds), with the pul
# preset's observation, actions, shield and LSD reading (ablation-warm.overrides.yaml), so
# the runs differ only in the reward (PUR vs DA-SLAM) and in whether LSD ends episodes.
#
#   pulslam sweep ablation-warm --out runs/ablation-warm        # from the repository root
#   pulslam plot-training runs/ablation-warm --group-by variant
#
# The budget (60,000 PPO steps per run) is what the 2-core machine allowed beside the rest;
# raise it with --fixed timesteps=N (a different spec digest: use a new --out).
name: ablation-warm
description: "baseline / lsd / full × 3 seeds, PPO from the shipped pul warm start"
fixed:
  world: generated:all
  backend: odometry
  n_envs: 2
  timesteps: 60000
  config: ablation-warm.overrides.yaml
axes:
  variant: [baseline, lsd, full]
  seed: [0, 1, 2]

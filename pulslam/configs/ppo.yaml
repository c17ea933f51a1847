# PPO presets of the three ablation variants (paper, "Ablation Experiment").
#
# Each variant is a partial pulslam config applied on top of the built-in defaults and
# below --config FILE and --set key=value. Training hyperparameters (section `train`) are the
# paper's Table 1 where it gives them; the rest are stable-baselines3's PPO defaults because
# the paper does not state them (marked "SB3 default").
#
#   baseline  uncertainty-based DRL of DA-SLAM: reward eq. 1 without the path penalty P_t
#             (reward.kind = dasl), no Lightweight Stagnation Detection
#   lsd       baseline + LSD (episodes also end on lidar static anomaly / map stagnation)
#   full      PUR reward (eq. 1-2, reward.kind = pur) + LSD: the paper's method
#
# A variant fixes reward.kind and lsd.enabled; changing them with --set is refused
# (choose the other variant instead).
#
# Deviation from Table 1 (LSD variants only): lsd.alpha = 0.9995 instead of 0.98. With the
# paper's alpha the lidar static detector fires during ordinary driving: consecutive 24-beam
# scans 0.2 s apart have a median cosine similarity of 0.9993 (benchmarks/lsd_drive.py,
# env2 productive drive: 82 % of steps above 0.98, first false alarm at step 15; env1 with
# random actions: every episode ends after exactly Omega = 10 steps), so no policy could learn.
# At 0.9995 the env2 drive raises 1 false alarm in 504 steps, random driving in env1 none,
# and a robot pushing against a wall is still detected after 10 steps (26 of 30 windows).
# --set lsd.alpha=0.98 restores the paper's value.

variants:
  baseline:
    description: "DA-SLAM reward (eq. 1 without P_t), no LSD"
    reward: {kind: dasl}
    lsd: {enabled: false}
    train: &table1
      total_timesteps: 350000   # Table 1 "training iteration" (env steps)
      batch_size: 64            # Table 1
      gamma: 0.99               # Table 1
      learning_rate: 0.0003     # Table 1
      n_steps: 2048             # SB3 default (rollout length per env)
      n_epochs: 10              # SB3 default
      clip_range: 0.2           # SB3 default
      ent_coef: 0.0             # SB3 default
      gae_lambda: 0.95          # SB3 default
      vf_coef: 0.5              # SB3 default
      max_grad_norm: 0.5        # SB3 default
      hidden: [64, 64]          # shared tanh backbone ("Neural Networks")
  lsd:
    description: "DA-SLAM reward (eq. 1 without P_t) + LSD"
    reward: {kind: dasl}
    lsd: {enabled: true, alpha: 0.9995}
    train: *table1
  full:
    description: "PUR reward (eq. 1-2) + LSD (the paper's method)"
    reward: {kind: pur}
    lsd: {enabled: true, alpha: 0.9995}
    train: *table1

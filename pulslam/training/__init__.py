"""Building blocks of :mod:`pulslam.train`: variant presets, environments, callbacks, checkpoints.

``variants`` (the three ablation presets of ``configs/ppo.yaml``), ``envs`` (vectorised
``ExplorationEnv`` with per-episode statistics), ``episodes`` (the per-episode CSV),
``checkpoints`` (atomic checkpoints with run metadata) and ``callbacks`` (SB3 callbacks that
write them). The public entry point is :func:`pulslam.train.train`.
"""

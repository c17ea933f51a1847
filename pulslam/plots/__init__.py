"""Figures (matplotlib, Agg-safe), one module per subject.

``worlds`` (world rasters), ``maps`` (SLAM maps and trajectories), ``training`` (ablation
curves), ``evaluation`` (Table 2 figures). Algorithms never plot; they return data that these
functions draw. Every function takes data and a path and writes the figure atomically.
"""

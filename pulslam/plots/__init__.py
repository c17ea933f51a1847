"""Figures (matplotlib, Agg-safe), one module per subject.

``style`` (the Okabe–Ito palette, method colours and labels, the map key, one writer for PNG,
PDF and SVG), ``worlds`` (world rasters), ``maps`` (SLAM maps and trajectories), ``training``
(ablation curves), ``evaluation`` (completeness, D-optimality and trajectory figures of an
evaluation, drawn from episode traces). Algorithms never plot; they return data that these
functions draw. Every function takes data and a path and writes the figure atomically.
"""

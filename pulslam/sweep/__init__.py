"""Training sweeps: a grid of ``pulslam train`` runs (seeds × variants × worlds × overrides)
on local processes or a Ray cluster.

>>> from pulslam.sweep import run_sweep                          # doctest: +SKIP
>>> result = run_sweep("ablation.yaml", "sweeps/ablation", executor="ray")  # doctest: +SKIP

Spec format: :mod:`pulslam.sweep.spec`; folder layout and resumption:
:mod:`pulslam.sweep.runner`; ``sweep.json`` and ``summary.csv``: :mod:`pulslam.sweep.record`;
executors: :mod:`pulslam.sweep.executors`.
"""

from pulslam.sweep.runner import SweepResult, run_sweep
from pulslam.sweep.spec import Cell, CellSettings, SweepSpec, load_spec, parse_spec

__all__ = ["Cell", "CellSettings", "SweepResult", "SweepSpec", "load_spec", "parse_spec",
           "run_sweep"]

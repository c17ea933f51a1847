"""The issue's bars on the real worlds with the gtsam backend (slow: minutes per episode).

Run with ``pytest -m slow tests/explore/test_bars.py``. Each method must finish by itself,
without a collision, within the common 1000 s cap, with map completeness ≥ 97 % (the run's
metric: share of the world's free cells whose grid cell was observed). The stricter
``completeness_free`` (cells mapped *free*) is bounded by the 5 cm grid's wall cells and the
grid's log-odds (see docs/exploration.md); it is checked against a 95 % floor.
"""

from __future__ import annotations

import pytest

from pulslam.explore.base import make_explorer
from pulslam.explore.runner import run_episode
from pulslam.run import ExplorationRun


@pytest.mark.slow
@pytest.mark.parametrize("world", ["env2", "env3", "env4", "tb3_house"])
@pytest.mark.parametrize("method", ["frontier", "rrt"])
def test_method_explores_world_with_gtsam(world: str, method: str) -> None:
    run = ExplorationRun(world, backend="gtsam", seed=0)
    run.reset(seed=0)
    result = run_episode(run, make_explorer(method, seed=0), max_time=1000.0)
    assert result.termination_reason == "finished"
    assert result.metrics.collisions == 0
    assert result.metrics.completeness >= 0.97
    assert result.metrics.completeness_free >= 0.95

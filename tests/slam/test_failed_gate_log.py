"""The csail log's loop end: the window search after a far failed gate closes it.

csail ends where it began, 1.8-2.7 m off after ~380 m: the gated search finds the first
keyframes but ICP from the estimate fails, and closures a few keyframes back reset the window
search's travel. With the default search after a far failed gate (expanded once at its
border) drift seed 1 meets the log's 0.38 m bar; without the expansion it does not
(docs/slam.md, "The CARMEN beam step; the window search after a far failed gate").
"""

from __future__ import annotations

from pathlib import Path

import pytest

from pulslam.slam.carmen import read_carmen
from pulslam.slam.config import LoopClosureConfig, SlamConfig
from pulslam.slam.offline import run_offline

CSAIL = (Path(__file__).resolve().parents[2] / "pulslam" / "data" / "carmen"
         / "csail-corrected.log.gz")
NOISE = (0.05, 0.01, 0.05, 0.5)
BAR_M = 0.38  # max(0.25 m, 0.1 % of the 380 m path)


@pytest.fixture(scope="module")
def csail_lasers():  # type: ignore[no-untyped-def]
    return read_carmen(CSAIL).lasers


def _run(lasers, **loop_closure: object) -> dict:  # type: ignore[no-untyped-def]
    cfg = SlamConfig(loop_closure=LoopClosureConfig(**loop_closure))
    return run_offline(lasers, backend="gtsam", config=cfg, seed=1, odom_noise=NOISE).stats


def test_the_far_failed_gate_search_closes_csails_loop(csail_lasers) -> None:  # type: ignore[no-untyped-def]
    closed = _run(csail_lasers)
    assert closed["ate_rmse_m"] <= BAR_M
    assert closed["ate_rmse_m"] <= closed["odometry_ate_rmse_m"] / 10
    windows = [r for r in closed["closures"]["records"]
               if r["source"] == "window" and r["outcome"] == "accepted"]
    assert any(r["row"] >= 380 for r in windows)  # the loop's end joined by a window pair
    unexpanded = _run(csail_lasers, window_failed_gate_expand=1.0)
    assert unexpanded["ate_rmse_m"] > BAR_M

"""Place recognition on the Infinite Corridor log: its revisits found, aliased matches refused."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pulslam.slam.carmen import read_carmen
from pulslam.slam.config import SlamConfig
from pulslam.slam.offline import run_offline
from pulslam.types import between

CORRIDOR = (Path(__file__).resolve().parents[2] / "pulslam" / "data" / "carmen"
            / "infinite-corridor-corrected.log.gz")


@pytest.mark.slow
def test_infinite_corridor_bar_with_place_recognition() -> None:
    """Seed 0, default config (≈ 30 s): the ATE bar holds only with place recognition.

    ATE ≤ max(0.25 m, 0.1 % of the 1,920 m path) and ≤ a tenth of odometry's; the place
    closures that entered are mostly right, and most place matches were refused.
    """
    log = read_carmen(CORRIDOR)
    run = run_offline(log.lasers, backend="gtsam", config=SlamConfig(), seed=0,
                      odom_noise=(0.05, 0.01, 0.05, 0.5))
    s = run.stats
    assert s["ate_rmse_m"] <= 1.92
    assert s["ate_rmse_m"] <= 0.1 * s["odometry_ate_rmse_m"]
    records = [r for r in s["closures"]["records"] if r["source"] == "place"]
    accepted = [r for r in records if r["outcome"] == "accepted"]
    assert len(accepted) >= 3  # at least one group
    errors = [np.hypot(*(np.array(r["delta"][:2]) - between(
        run.reference[r["candidate_row"]], run.reference[r["row"]])[:2])) for r in accepted]
    assert np.median(errors) < 0.3
    rejected = [r for r in records if r["outcome"] == "rejected"]
    assert len(rejected) > len(accepted)
    assert {r["reason"] for r in rejected} <= {"drift", "window", "inconsistent", "no_group",
                                               "fitness", "rmse", "match_failed",
                                               "correction", "optimizer", "ambiguous"}

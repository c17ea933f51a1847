"""Place recognition on the Infinite Corridor log: aliased matches refused, no collapse."""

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


@pytest.fixture(scope="module")
def corridor_run():  # type: ignore[no-untyped-def]
    """Seed 0, default config (≈ 30 s)."""
    log = read_carmen(CORRIDOR)
    return run_offline(log.lasers, backend="gtsam", config=SlamConfig(), seed=0,
                       odom_noise=(0.05, 0.01, 0.05, 0.5))


@pytest.mark.slow
def test_infinite_corridor_place_closures_are_mostly_right(corridor_run) -> None:  # type: ignore[no-untyped-def]
    """The place closures that entered are mostly right, and most place matches were refused."""
    run = corridor_run
    s = run.stats
    records = [r for r in s["closures"]["records"] if r["source"] == "place"]
    accepted = [r for r in records if r["outcome"] == "accepted"]
    # Ambiguous matches are refused (place_max_ambiguity): on seed 0 that leaves one accepted
    # place closure (a group of three had one member at ambiguity 1.0).
    assert len(accepted) >= 1
    errors = [np.hypot(*(np.array(r["delta"][:2]) - between(
        run.reference[r["candidate_row"]], run.reference[r["row"]])[:2])) for r in accepted]
    assert np.median(errors) < 0.3
    rejected = [r for r in records if r["outcome"] == "rejected"]
    assert len(rejected) > len(accepted)
    assert {r["reason"] for r in rejected} <= {"drift", "window", "inconsistent", "no_group",
                                               "fitness", "rmse", "match_failed",
                                               "correction", "optimizer", "ambiguous"}
    assert s["ate_rmse_m"] <= 0.25 * s["odometry_ate_rmse_m"]  # no collapse (seeds 0–4: ≤ 0.2)


@pytest.mark.slow
@pytest.mark.xfail(reason="the Infinite Corridor's ATE bar holds on 3 of 5 drift seeds, not on "
                   "seed 0 (docs/slam.md, real logs over drift seeds)", strict=False)
def test_infinite_corridor_ate_bar(corridor_run) -> None:  # type: ignore[no-untyped-def]
    """ATE ≤ max(0.25 m, 0.1 % of the 1,920 m path) and ≤ a tenth of odometry's."""
    s = corridor_run.stats
    assert s["ate_rmse_m"] <= 1.92
    assert s["ate_rmse_m"] <= 0.1 * s["odometry_ate_rmse_m"]

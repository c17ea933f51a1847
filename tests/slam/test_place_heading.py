"""The heading bound of place closures: a corridor turned by π/2 is not the same place.

The Infinite Corridor log with its returns cut at 8 m (an 8 m laser) and drift seed 1: the
scan-context descriptor matches keyframe 1217 to keyframe 676, a corridor 21 m away and
turned by −1.5 rad, and a group of such hypotheses agrees with itself. The graph's heading
std at the two keyframes is ≈ 0.1 and 0.03 rad.

The group "agrees" only through the vacuous support of a local loop far down the chain:
with informative support (the default) it never forms, bound or not. The bound's own part is
shown with the plain pairwise test (``consistency_informative=false``, groups of 3).
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from pulslam.config import load_config
from pulslam.slam.carmen import CarmenLaser, read_carmen
from pulslam.slam.log_variants import LogVariant
from pulslam.slam.offline import run_offline
from pulslam.types import between

CORRIDOR = (Path(__file__).resolve().parents[2] / "pulslam" / "data" / "carmen"
            / "infinite-corridor-corrected.log.gz")
DRIFT = (0.05, 0.01, 0.05, 0.5)


@pytest.fixture(scope="module")
def short_range_corridor() -> list[CarmenLaser]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        lasers = read_carmen(CORRIDOR).lasers[:1300]
    return LogVariant(max_range=8.0).apply(lasers)


PLAIN_PCM = ("slam.loop_closure.consistency_informative=false",
             "slam.loop_closure.consistency_min_group=3")


def _place_records(lasers: list[CarmenLaser], *overrides: str) -> tuple[float, list[dict]]:
    run = run_offline(lasers, backend="gtsam", config=load_config(None, overrides).slam,
                      seed=1, odom_noise=DRIFT)
    ref = np.array([las.pose for las in lasers])
    records = []
    for r in run.backend.closure_records()["records"]:  # type: ignore[attr-defined]
        if r["source"] != "place":
            continue
        err = between(between(ref[r["candidate_row"]], ref[r["row"]]), np.asarray(r["delta"]))
        records.append({**r, "error_m": math.hypot(err[0], err[1])})
    return run.stats["ate_rmse_m"], records


def test_a_place_closure_turning_the_estimate_by_many_sigma_is_refused(
        short_range_corridor: list[CarmenLaser]) -> None:
    ate, records = _place_records(short_range_corridor, *PLAIN_PCM)
    refused = [r for r in records if r["reason"] == "heading"]
    assert refused and all(abs(r["heading_correction_rad"]) > 1.0 for r in refused)
    accepted = [r for r in records if r["outcome"] == "accepted"]
    assert accepted and all(abs(r["heading_correction_rad"]) < 0.2 for r in accepted)
    assert ate < 1.28  # this part of the log's bar: 0.1 % of its 1.28 km


def test_without_the_bound_the_turned_corridor_is_accepted(
        short_range_corridor: list[CarmenLaser]) -> None:
    ate, records = _place_records(short_range_corridor, *PLAIN_PCM,
                                  "slam.loop_closure.place_heading_sigmas=0")
    turned = [r for r in records if r["outcome"] == "accepted"
              and abs(r["heading_correction_rad"]) > 1.0]
    assert turned and max(r["error_m"] for r in turned) > 10.0
    assert not any(r["reason"] == "heading" for r in records)
    assert ate > 5.0


def test_with_informative_support_the_turned_group_never_forms(
        short_range_corridor: list[CarmenLaser]) -> None:
    _, records = _place_records(short_range_corridor, "slam.loop_closure.place_heading_sigmas=0")
    turned = [r for r in records if abs(r.get("heading_correction_rad", 0.0)) > 1.0]
    assert turned  # the descriptor still offers the turned corridor ...
    assert not any(r["outcome"] == "accepted" for r in turned)  # ... but no group takes it

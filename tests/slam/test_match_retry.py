"""A keyframe match that fails in a large turn is retried from a correlative search.

freiburg-101 with every second scan (consecutive scans up to 2 m and 1 rad apart) and drift
seed 1: in three turns of about 1 rad the odometry's heading is 0.12–0.15 rad (2–2.5 σ) off;
ICP from there fails (fitness 0.19–0.38) or stops in a side minimum that the odometry gate
refuses, and the odometry's error stays in the map.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

from pulslam.config import load_config
from pulslam.slam.carmen import CarmenLaser, read_carmen
from pulslam.slam.log_variants import LogVariant
from pulslam.slam.offline import run_offline

FREIBURG_101 = (Path(__file__).resolve().parents[2] / "pulslam" / "data" / "carmen"
                / "freiburg-101-corrected.log.gz")
DRIFT = (0.05, 0.01, 0.05, 0.5)


@pytest.fixture(scope="module")
def sparse_log() -> list[CarmenLaser]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return LogVariant(every=2).apply(read_carmen(FREIBURG_101).lasers)


def _run(lasers: list[CarmenLaser], *overrides: str) -> dict:
    return run_offline(lasers, backend="gtsam", config=load_config(None, overrides).slam,
                       seed=1, odom_noise=DRIFT).stats


def test_the_retried_match_keeps_the_turns(sparse_log: list[CarmenLaser]) -> None:
    stats = _run(sparse_log)
    assert stats["ate_rmse_m"] <= 0.25  # the log's bar (0.1 % of 207 m is less)
    assert stats["ate_rmse_m"] <= 0.1 * stats["odometry_ate_rmse_m"]
    assert stats["statuses"].get("matcher_diverged", 0) <= 1


def test_without_the_retry_the_turns_keep_the_odometrys_error(
        sparse_log: list[CarmenLaser]) -> None:
    # the coarse first alignment fixes these turns too (below), and poor-fit matches some of
    # them: both off, to see the retry's part
    stats = _run(sparse_log, "slam.pose_graph.retry_sigmas=0", "slam.matcher.coarse_voxel=0",
                 "slam.pose_graph.poor_fit_min_fitness=0")
    assert stats["statuses"]["matcher_diverged"] >= 3
    assert stats["ate_rmse_m"] > 0.5


def test_the_coarse_first_alignment_alone_keeps_the_turns(
        sparse_log: list[CarmenLaser]) -> None:
    # a turn of ≈ 1 rad between scans, its guess 3σ wide: the coarse pass finds the heading
    stats = _run(sparse_log, "slam.pose_graph.retry_sigmas=0")
    assert stats["statuses"].get("matcher_diverged", 0) == 0
    assert stats["ate_rmse_m"] <= 0.25

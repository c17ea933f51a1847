"""Scan consistency: pair corrections of consecutive scans, from exact ray-cast scans."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from _logs import intel_head
from _slam_scans import cast, corridor, room

from pulslam.errors import InvalidArgumentError
from pulslam.slam.scan_consistency import pair_corrections
from pulslam.types import compose


def _drive() -> tuple[np.ndarray, list[np.ndarray]]:
    """Five poses 0.3 m / 0.1 rad apart in the irregular room and their exact scans."""
    poses = [np.array([1.5, 3.0, 0.0])]
    for _ in range(4):
        poses.append(compose(poses[-1], np.array([0.3, 0.0, 0.1])))
    arr = np.array(poses)
    return arr, [cast(room(), p, range_max=8.0).points() for p in arr]


def test_true_poses_need_no_correction() -> None:
    poses, points = _drive()
    pc = pair_corrections(poses, points, [0, 1, 2, 3, 4])
    assert pc.pairs.tolist() == [[0, 1], [1, 2], [2, 3], [3, 4]]
    # Exact scans; the floor (≈ 1 mm) is the line fits' own error at corners.
    assert np.all(pc.translation < 2e-3) and np.all(pc.rotation < 1e-3)
    assert np.all(pc.residual < 0.02)
    s = pc.summary()
    assert s["pairs"] == 4 and s["refined"] == 4 and s["correction_mean_m"] < 2e-3


def test_a_misplaced_scan_shows_in_both_of_its_pairs() -> None:
    poses, points = _drive()
    moved = poses.copy()
    moved[2] = compose(poses[2], np.array([0.04, -0.03, 0.0]))  # 5 cm off, in its own frame
    pc = pair_corrections(moved, points, [0, 1, 2, 3, 4])
    assert pc.translation[0] < 2e-3 and pc.translation[3] < 2e-3
    assert pc.translation[1] == pytest.approx(0.05, abs=3e-3)  # scan 2 onto scan 1
    assert pc.translation[2] == pytest.approx(0.05, abs=5e-3)  # scan 3 onto scan 2
    assert pc.chi2[1] > 100 * max(pc.chi2[0], 1e-6)
    # Only the checked rows count: skipping the misplaced scan leaves a consistent pair.
    assert pair_corrections(moved, points, [1, 3]).translation[0] < 2e-3


def test_the_chi2_discounts_a_corridors_axis() -> None:
    walls = corridor()
    poses = np.array([[0.0, 1.0, 0.0], [0.5, 1.0, 0.0]])
    points = [cast(walls, p, range_max=8.0).points() for p in poses]
    across = poses.copy()
    across[1, 1] += 0.05
    along = poses.copy()
    along[1, 0] += 0.05
    chi_across = pair_corrections(across, points, [0, 1]).chi2[0]
    chi_along = pair_corrections(along, points, [0, 1]).chi2[0]
    assert chi_across > 100 * max(chi_along, 1e-6)


def test_scans_too_sparse_to_refine_are_nan() -> None:
    poses, points = _drive()
    points[1] = points[1][:5]
    pc = pair_corrections(poses, points, [0, 1, 2])
    assert np.isnan(pc.translation).all()
    assert pc.summary() == {"pairs": 2, "refined": 0}


@pytest.mark.parametrize(("rows", "message"), [([0], "at least 2"), ([0, 9], "within"),
                                               ([2, 1], "increase")])
def test_bad_rows_are_refused(rows: list[int], message: str) -> None:
    poses, points = _drive()
    with pytest.raises(InvalidArgumentError, match=message):
        pair_corrections(poses, points, rows)


def test_poses_and_scans_must_pair() -> None:
    poses, points = _drive()
    with pytest.raises(InvalidArgumentError, match="one per scan"):
        pair_corrections(poses[:3], points, [0, 1])


def test_cli_reports_both_pose_sets(tmp_path: Path) -> None:
    """``--scan-consistency`` on the first 40 Intel scans: the estimate and the reference."""
    from pulslam.cli import main

    short = tmp_path / "short.log"
    short.write_text("".join(intel_head(40)))
    main(["slam", "--log", str(short), "--out", str(tmp_path / "out"), "--scan-consistency"])
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    cons = summary["scan_consistency"]
    assert set(cons) == {"estimate", "reference"}
    for part in cons.values():
        assert part["pairs"] == summary["keyframes"] - 1 and part["refined"] > 30
        assert 0.0 < part["correction_mean_m"] < 0.2

"""Trajectory metrics: Umeyama alignment and ATE by hand, and against ``evo`` when installed."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from pulslam.interop.tum import write_tum
from pulslam.slam.metrics import (
    ate_rmse,
    relative_errors,
    relative_pose_errors,
    umeyama_alignment,
)
from pulslam.types import compose


def _rot2(a: float) -> np.ndarray:
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


def test_umeyama_recovers_a_known_rigid_motion_in_2d_and_3d() -> None:
    rng = np.random.default_rng(0)
    src = rng.normal(size=(30, 2))
    dst = src @ _rot2(0.7).T + np.array([2.0, -1.0])
    rot, t, s = umeyama_alignment(src, dst)
    np.testing.assert_allclose(rot, _rot2(0.7), atol=1e-12)
    np.testing.assert_allclose(t, [2.0, -1.0], atol=1e-12)
    assert s == 1.0
    # 3D with scale: a rotation about an oblique axis (Rodrigues by hand).
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    r3 = np.eye(3) + math.sin(0.4) * k + (1 - math.cos(0.4)) * k @ k
    src3 = rng.normal(size=(25, 3))
    dst3 = 1.5 * src3 @ r3.T + np.array([0.1, 0.2, 0.3])
    rot3, t3, s3 = umeyama_alignment(src3, dst3, with_scale=True)
    np.testing.assert_allclose(rot3, r3, atol=1e-12)
    np.testing.assert_allclose(t3, [0.1, 0.2, 0.3], atol=1e-12)
    assert s3 == pytest.approx(1.5, abs=1e-12)


def test_umeyama_never_returns_a_reflection() -> None:
    src = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    dst = src * np.array([1.0, -1.0])  # a mirror image: the best *rotation* is returned
    rot, _, _ = umeyama_alignment(src, dst)
    assert np.linalg.det(rot) == pytest.approx(1.0)


def test_ate_by_hand() -> None:
    # A 2 m square; the estimate is the square scaled by 1.1 about its centre, rotated by 90°
    # and shifted. Alignment undoes rotation and shift but not scale: each corner stays
    # 0.1 · √2 m off, so the aligned ATE is 0.1 √2; unaligned it is the raw distances.
    ref = np.array([[0.0, 0, 0], [2, 0, 0], [2, 2, 0], [0, 2, 0]])
    est = ref.copy()
    est[:, :2] = (1.1 * (ref[:, :2] - 1.0)) @ _rot2(math.pi / 2).T + np.array([5.0, -3.0])
    assert ate_rmse(est, ref, align=True) == pytest.approx(0.1 * math.sqrt(2), abs=1e-12)
    raw = math.sqrt(np.mean(np.sum((est[:, :2] - ref[:, :2]) ** 2, axis=1)))
    assert ate_rmse(est, ref) == pytest.approx(raw, abs=1e-12)


def test_relative_errors_by_hand() -> None:
    ref = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]])
    est = np.array([[0.0, 0, 0], [1.1, 0, 0.1], compose([1.1, 0, 0.1], [1.0, 0.0, 0.0])])
    et, er = relative_pose_errors(est, ref)
    np.testing.assert_allclose(et, [0.1, 0.0], atol=1e-12)
    np.testing.assert_allclose(er, [0.1, 0.0], atol=1e-12)
    assert relative_errors(est, ref, np.array([0, 2]))[0] == pytest.approx(
        math.hypot(*(compose([1.1, 0, 0.1], [1.0, 0, 0])[:2] - [2.0, 0])))


def _drive(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    ref = [np.zeros(3)]
    est = [np.array([0.3, -0.2, 0.4])]
    for _ in range(n - 1):
        u = np.array([0.5, 0.0, rng.uniform(-0.4, 0.4)])
        ref.append(compose(ref[-1], u))
        est.append(compose(est[-1], u + rng.normal(scale=[0.02, 0.01, 0.01])))
    return np.array(est), np.array(ref)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_matches_evo(tmp_path: Path, seed: int) -> None:
    """ATE (SE(3) Umeyama, ``evo_ape -a``) and RPE (``evo_rpe --delta 1``) agree to 1e-6."""
    pytest.importorskip("evo", reason="optional cross-check: pip install evo")
    from evo.core import metrics, sync
    from evo.tools import file_interface

    est, ref = _drive(200, seed)
    stamps = np.arange(len(est)) * 0.1
    write_tum(tmp_path / "est.tum", stamps, est)
    write_tum(tmp_path / "ref.tum", stamps, ref)
    traj_ref = file_interface.read_tum_trajectory_file(str(tmp_path / "ref.tum"))
    traj_est = file_interface.read_tum_trajectory_file(str(tmp_path / "est.tum"))
    traj_ref, traj_est = sync.associate_trajectories(traj_ref, traj_est)
    traj_est.align(traj_ref)
    ape = metrics.APE(metrics.PoseRelation.translation_part)
    ape.process_data((traj_ref, traj_est))
    assert ate_rmse(est, ref, align=True) == pytest.approx(
        ape.get_statistic(metrics.StatisticsType.rmse), abs=1e-6)
    traj_ref = file_interface.read_tum_trajectory_file(str(tmp_path / "ref.tum"))
    traj_est = file_interface.read_tum_trajectory_file(str(tmp_path / "est.tum"))
    rpe = metrics.RPE(metrics.PoseRelation.translation_part, delta=1,
                      delta_unit=metrics.Unit.frames, all_pairs=False)
    rpe.process_data((traj_ref, traj_est))
    et, _ = relative_pose_errors(est, ref)
    np.testing.assert_allclose(et, rpe.error, atol=1e-6)
    assert relative_errors(est, ref, np.arange(len(est)))[0] == pytest.approx(
        rpe.get_statistic(metrics.StatisticsType.mean), abs=1e-6)

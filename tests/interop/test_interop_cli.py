"""``pulslam record`` and ``pulslam slam --bag / --g2o`` through the real CLI entry point."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pulslam.cli import main
from pulslam.interop.g2o import read_g2o, write_g2o
from pulslam.interop.manhattan import generate_manhattan
from pulslam.interop.rosbag import read_bag
from pulslam.interop.tum import read_tum


def _run(argv, capsys):
    try:
        main(argv)
        code = 0
    except SystemExit as exc:
        code = int(exc.code or 0)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_record_then_slam_on_the_bag(tmp_path, capsys):
    bag = tmp_path / "ep"
    code, out, _ = _run(["record", "--world", "env1", "--steps", "25", "--seed", "4",
                         "--out", str(bag)], capsys)
    assert code == 0 and "/ground_truth" in out
    ep = read_bag(bag)
    assert len(ep) == 26
    # same seed → the same episode, bit for bit
    code, _, _ = _run(["record", "--world", "env1", "--max-time", "5", "--seed", "4",
                       "--out", str(tmp_path / "again")], capsys)
    again = read_bag(tmp_path / "again")
    assert code == 0 and len(again) == 26
    for a, b in zip(ep.scans, again.scans, strict=True):
        np.testing.assert_array_equal(a.ranges, b.ranges)
    np.testing.assert_array_equal(ep.odom_poses, again.odom_poses)
    # an existing bag is not overwritten without --force
    code, _, err = _run(["record", "--world", "env1", "--steps", "3", "--out", str(bag)],
                        capsys)
    assert code == 2 and "pass --force" in err
    out_dir = tmp_path / "slam"
    code, out, err = _run(["slam", "--bag", str(bag), "--out", str(out_dir), "--backend",
                           "odometry"], capsys)
    assert code == 0, err
    stamps, traj = read_tum(out_dir / "trajectory.tum")
    np.testing.assert_allclose(stamps, ep.stamps, atol=1e-9)
    np.testing.assert_allclose(traj, ep.odom_poses, atol=1e-9)  # odometry backend = odometry
    summary = json.loads((out_dir / "summary.json").read_text())
    assert summary["scans"] == 26
    assert (out_dir / "map.pgm").exists() and (out_dir / "map.yaml").exists()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--steps", "5", "--max-time", "1"], "exactly one of --steps"),
        (["--steps", "5", "--policy", "dance"], "--policy 'dance'"),
        (["--steps", "5", "--format", "ros3"], "--format 'ros3'"),
        (["--steps", "0"], "--steps 0"),
    ],
)
def test_record_bad_arguments(tmp_path, capsys, argv, message):
    code, _, err = _run(["record", "--world", "env1", "--out", str(tmp_path / "b"), *argv],
                        capsys)
    assert code == 2 and message in err
    assert not (tmp_path / "b").exists()


def test_slam_bag_with_wrong_topic_is_one_line_error(tmp_path, capsys):
    bag = tmp_path / "ep"
    _run(["record", "--world", "env1", "--steps", "3", "--out", str(bag)], capsys)
    code, _, err = _run(["slam", "--bag", str(bag), "--out", str(tmp_path / "o"),
                         "--scan-topic", "/laser", "--backend", "odometry"], capsys)
    assert code == 2
    assert err.count("\n") == 1 and "no topic '/laser'; the bag has: /ground_truth" in err


@pytest.mark.parametrize("method", ["lm", "isam2"])
def test_slam_g2o_on_a_manhattan_graph(tmp_path, capsys, method):
    ds = generate_manhattan(300, seed=6, grid_size=8)
    src = write_g2o(tmp_path / "m.g2o", ds.graph)
    out_dir = tmp_path / method
    code, out, err = _run(["slam", "--g2o", str(src), "--out", str(out_dir), "--method",
                           method], capsys)
    assert code == 0, err
    summary = json.loads((out_dir / "summary.json").read_text())
    dof = 3 * (summary["edges"] - summary["vertices"] + 1)
    assert abs(summary["final_chi2"] - dof) < 5 * np.sqrt(2 * dof)
    assert summary["initial_chi2"] > 10 * summary["final_chi2"]
    optimized = read_g2o(out_dir / "optimized.g2o")
    err_pos = np.linalg.norm(optimized.poses[:, :2] - ds.truth[:, :2], axis=1)
    assert err_pos.max() < 0.5
    assert "final_chi2" in out


def test_record_start_pose_and_ros1_format(tmp_path, capsys):
    bag = tmp_path / "ep.bag"
    code, _, err = _run(["record", "--world", "env1", "--steps", "4", "--start", "1.0,1.0,0.5",
                         "--policy", "random", "--format", "ros1", "--out", str(bag)], capsys)
    assert code == 0, err
    ep = read_bag(bag)
    np.testing.assert_allclose(ep.truth[0], [1.0, 1.0, 0.5], atol=1e-12)
    np.testing.assert_allclose(ep.odom_poses[0], [1.0, 1.0, 0.5], atol=1e-12)


def test_slam_g2o_unknown_line_error_or_warning(tmp_path, capsys):
    src = tmp_path / "x.g2o"
    src.write_text("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1.2 0 0\nEDGE_SE3:QUAT 0 1 0 0 0 0 0 0 1\n"
                   "EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\n")
    code, _, err = _run(["slam", "--g2o", str(src), "--out", str(tmp_path / "a")], capsys)
    assert code == 2 and "x.g2o:3: unknown g2o line type 'EDGE_SE3:QUAT'" in err
    code, _, err = _run(["slam", "--g2o", str(src), "--out", str(tmp_path / "b"),
                         "--ignore-unknown"], capsys)
    assert code == 0
    assert "pulslam: warning:" in err and "EDGE_SE3:QUAT ×1 (line 3)" in err
    summary = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert summary["skipped_lines"] == 1 and summary["final_chi2"] < 1e-12

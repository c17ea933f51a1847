"""TUM trajectory files: write → read round trip and bad input."""

from __future__ import annotations

import numpy as np
import pytest

from pulslam.errors import DataFormatError
from pulslam.interop.tum import quaternion_to_yaw, read_tum, write_tum, yaw_to_quaternion


def test_round_trip_preserves_stamps_positions_and_headings(tmp_path):
    rng = np.random.default_rng(7)
    stamps = np.cumsum(rng.uniform(0.01, 0.3, size=50)) + 1.7e9
    poses = np.column_stack((rng.normal(0, 20, 50), rng.normal(0, 20, 50),
                             rng.uniform(-np.pi, np.pi, 50)))
    poses[0, 2] = np.pi  # the boundary of (−π, π]
    path = write_tum(tmp_path / "traj.tum", stamps, poses)
    got_stamps, got_poses = read_tum(path)
    np.testing.assert_array_equal(got_stamps, stamps)
    np.testing.assert_array_equal(got_poses[:, :2], poses[:, :2])
    np.testing.assert_allclose(got_poses[:, 2], poses[:, 2], atol=1e-14, rtol=0)


def test_file_is_tum_layout_with_quaternion_about_z(tmp_path):
    write_tum(tmp_path / "t.tum", np.array([1.5]), np.array([[1.0, 2.0, np.pi / 2]]))
    lines = (tmp_path / "t.tum").read_text().splitlines()
    assert lines[0].startswith("#")
    values = [float(v) for v in lines[1].split()]
    assert values[:4] == [1.5, 1.0, 2.0, 0.0]
    np.testing.assert_allclose(values[4:], [0, 0, np.sqrt(0.5), np.sqrt(0.5)], atol=1e-15)


def test_yaw_of_tilted_and_unnormalised_quaternions():
    q = 3.0 * yaw_to_quaternion(np.array([0.3, -2.0]))
    np.testing.assert_allclose(quaternion_to_yaw(q), [0.3, -2.0], atol=1e-15)
    # a roll of 0.1 rad about x after a yaw of 0.5 keeps the yaw
    cy, sy, cr, sr = np.cos(0.25), np.sin(0.25), np.cos(0.05), np.sin(0.05)
    q_zyx = np.array([[cy * sr, sy * sr, sy * cr, cy * cr]])
    np.testing.assert_allclose(quaternion_to_yaw(q_zyx), [0.5], atol=1e-12)


def test_bad_line_names_file_and_line(tmp_path):
    path = tmp_path / "bad.tum"
    path.write_text("# header\n0 1 2 0 0 0 0 1\n1 2 3 0 0 0\n")
    with pytest.raises(DataFormatError, match=r"bad\.tum:3: expected 8 numbers"):
        read_tum(path)

"""The 2-D Scan Context descriptor and its index, against hand-made geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _slam_scans import cast, room

from pulslam.errors import InvalidArgumentError
from pulslam.slam.place_recognition import PlaceIndex, aligned_distance, ring_key, scan_context


def _points(pose: np.ndarray) -> np.ndarray:
    """Robot-frame points of an exact 360-beam scan of the test room from ``pose``.

    The beams lie at whole degrees, so every 6th falls on a 6° sector boundary, where
    round-off would pick either side: the points are turned by a quarter sector (1.5°), as if
    the sensor were mounted so.
    """
    pts = cast(room(), pose, range_max=10.0).points()
    c, s = math.cos(math.radians(1.5)), math.sin(math.radians(1.5))
    return pts @ np.array([[c, s], [-s, c]])


def test_scan_context_bins_points_by_ring_and_sector_by_hand() -> None:
    # 4 rings of 1 m, 4 sectors of 90° starting at −π: (0.5, 0.5) is ring 0, bearing 45° →
    # sector 2; (−2.5, 0.1) is ring 2, bearing ≈ 178° → sector 3; (0, −3.5) ring 3, −90° →
    # sector 1; a point at 5 m is beyond the radius.
    pts = np.array([[0.5, 0.5], [-2.5, 0.1], [0.0, -3.5], [5.0, 0.0]])
    d = scan_context(pts, rings=4, sectors=4, radius=4.0)
    expected = np.zeros((4, 4))
    expected[0, 2] = expected[2, 3] = expected[3, 1] = 1.0
    np.testing.assert_array_equal(d, expected)
    np.testing.assert_allclose(ring_key(d), [0.25, 0.0, 0.25, 0.25])


def test_turning_the_robot_shifts_sectors_and_the_yaw_is_recovered() -> None:
    sectors = 60
    step = 2 * math.pi / sectors
    a = np.array([3.5, 4.0, 0.3])
    for k in (0, 7, -11, 29):
        b = a + np.array([0.0, 0.0, k * step])  # same place, turned by k sectors
        da = scan_context(_points(a), 20, sectors, 10.0)
        db = scan_context(_points(b), 20, sectors, 10.0)
        np.testing.assert_allclose(ring_key(da), ring_key(db))  # heading-invariant key
        dist, yaw = aligned_distance(db, da)
        assert dist < 0.05
        assert math.remainder(yaw - k * step, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


def test_other_places_are_farther_than_the_same_place_turned() -> None:
    here = scan_context(_points(np.array([2.5, 4.0, 0.0])), 20, 60, 10.0)
    turned = scan_context(_points(np.array([2.5, 4.1, 2.0])), 20, 60, 10.0)
    elsewhere = scan_context(_points(np.array([4.0, 4.5, 0.0])), 20, 60, 10.0)
    assert aligned_distance(turned, here)[0] < aligned_distance(elsewhere, here)[0]


def test_index_returns_eligible_keyframes_nearest_first() -> None:
    index = PlaceIndex(20, 60, 10.0)
    poses = [np.array([2.5, 4.0, 0.0]), np.array([4.0, 4.5, 1.0]), np.array([6.5, 1.5, -2.0])]
    for k, p in enumerate(poses):
        index.add(10 * k, index.describe(_points(p)))
    assert len(index) == 3
    query = index.describe(_points(np.array([4.05, 4.45, -0.5])))
    eligible = np.ones(30, dtype=bool)
    found = index.query(query, eligible, count=3, max_distance=1.0)
    assert found[0].keyframe == 10
    assert math.remainder(found[0].yaw - (-1.5), 2 * math.pi) == pytest.approx(0.0, abs=0.11)
    eligible[10] = False
    assert all(m.keyframe != 10 for m in index.query(query, eligible, 3, 1.0))
    assert index.query(query, eligible, 3, max_distance=1e-6) == []


def test_bad_shapes_are_refused() -> None:
    with pytest.raises(InvalidArgumentError, match="rings"):
        scan_context(np.zeros((3, 2)), rings=0, sectors=4, radius=1.0)
    with pytest.raises(InvalidArgumentError, match="shape"):
        aligned_distance(np.zeros((2, 4)), np.zeros((2, 5)))

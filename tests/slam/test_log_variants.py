"""Thinned log variants: every k-th scan, a shorter laser, a narrower one."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from _logs import intel_head

from pulslam.errors import InvalidArgumentError
from pulslam.slam.carmen import CarmenLaser
from pulslam.slam.log_variants import LogVariant
from pulslam.types import Scan


def _lasers(n: int) -> list[CarmenLaser]:
    angles = np.radians(np.arange(-90.0, 90.5, 1.0))  # 181 beams, −90° … +90°
    out = []
    for k in range(n):
        ranges = np.full(len(angles), 5.0 + k)
        ranges[0], ranges[1], ranges[2] = np.inf, np.nan, 12.0
        scan = Scan(ranges=ranges, angles=angles, time=float(k), range_min=0.02, range_max=50.0)
        out.append(CarmenLaser(scan=scan, pose=np.array([k, 0.0, 0.1 * k]),
                               odom_pose=np.zeros(3), time=float(k), line=k + 1))
    return out


def test_every_keeps_the_first_and_every_kth_scan_with_their_poses() -> None:
    lasers = _lasers(7)
    thinned = LogVariant(every=3).apply(lasers)
    assert [las.line for las in thinned] == [1, 4, 7]
    assert np.allclose([las.pose for las in thinned], [[0, 0, 0], [3, 0, 0.3], [6, 0, 0.6]])
    assert len(lasers) == 7  # the input is left as it was


def test_max_range_turns_far_returns_into_no_returns() -> None:
    lasers = _lasers(2)
    (first, second) = LogVariant(max_range=5.5).apply(lasers)
    assert first.scan.range_max == 5.5
    assert np.isinf(first.scan.ranges[2])  # 12 m > 5.5 m
    assert np.isnan(first.scan.ranges[1])  # invalid stays invalid
    assert np.all(first.scan.ranges[3:] == 5.0)  # 5 m ≤ 5.5 m kept
    assert np.all(np.isinf(second.scan.ranges[3:]))  # 6 m > 5.5 m
    assert lasers[0].scan.ranges[2] == 12.0  # the original scan is unchanged
    assert first.scan.points().shape == (178, 2)


def test_crop_fov_keeps_the_beams_within_half_the_angle_of_the_heading() -> None:
    (cropped,) = LogVariant(fov=math.radians(90.0)).apply(_lasers(1))
    deg = np.degrees(cropped.scan.angles)
    assert len(deg) == 91 and deg[0] == pytest.approx(-45.0) and deg[-1] == pytest.approx(45.0)
    assert len(cropped.scan.ranges) == 91
    # A crop as wide as the scan keeps every beam, the ones at ±90° included.
    (whole,) = LogVariant(fov=math.pi).apply(_lasers(1))
    assert len(whole.scan.angles) == 181


def test_identity_and_record() -> None:
    assert LogVariant().is_identity and not LogVariant(every=2).is_identity
    assert LogVariant(every=2, max_range=8.0, fov=math.radians(120)).describe() == {
        "every": 2, "max_range_m": 8.0, "fov_deg": 120.0}


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"every": 0}, "every"), ({"every": 1.5}, "every"), ({"max_range": 0.0}, "max_range"),
    ({"max_range": math.inf}, "max_range"), ({"fov": 0.0}, "fov"), ({"fov": 7.0}, "fov"),
])
def test_invalid_variants_name_their_field(kwargs: dict, field: str) -> None:
    with pytest.raises(InvalidArgumentError, match=field):
        LogVariant(**kwargs)


def test_cli_runs_a_thinned_log_and_refuses_bad_values(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from pulslam.cli import main

    short = tmp_path / "short.log"
    short.write_text("".join(intel_head(40)))
    out = tmp_path / "out"
    main(["slam", "--log", str(short), "--out", str(out), "--every", "2", "--max-range", "8",
          "--crop-fov", "120"])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["scans"] == 20
    assert summary["variant"] == {"every": 2, "max_range_m": 8.0, "fov_deg": 120.0}
    assert summary["laser"]["beams"] == 121 and summary["laser"]["first_deg"] == -60.0
    assert "scan_consistency" not in summary
    capsys.readouterr()
    for option, value in (("--every", "0"), ("--max-range", "-1"), ("--crop-fov", "400")):
        with pytest.raises(SystemExit) as exc:
            main(["slam", "--log", str(short), "--out", str(tmp_path / "bad"), option, value])
        err = capsys.readouterr().err
        assert exc.value.code == 2 and option in err and len(err.strip().splitlines()) == 1
        assert not (tmp_path / "bad").exists()
    with pytest.raises(SystemExit) as exc:
        main(["slam", "--log", str(short), "--out", str(tmp_path / "few"), "--every", "100"])
    assert exc.value.code == 2 and "every 100th" in capsys.readouterr().err

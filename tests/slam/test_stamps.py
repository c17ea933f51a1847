"""Degenerate log time stamps: detection, the synthesis rule, and offline runs that ignore them."""

from __future__ import annotations

import json
import random
from pathlib import Path

import numpy as np
import pytest
from _logs import intel_head

from pulslam.config import PulslamConfig
from pulslam.errors import DataFormatError
from pulslam.interop.carmen_log import run_carmen_log
from pulslam.interop.tum import read_tum
from pulslam.slam.carmen import read_carmen
from pulslam.slam.stamps import FALLBACK_PERIOD, StampWarning, check_stamps


def test_increasing_stamps_are_kept() -> None:
    t = np.array([0.5, 0.7, 1.25, 3.0])
    check = check_stamps(t)
    assert not check.synthesised and check.non_increasing == 0
    np.testing.assert_array_equal(check.stamps, t)


@pytest.mark.parametrize(
    ("stamps", "period", "bad"),
    [
        ([5.0, 5.0, 5.0, 5.0], FALLBACK_PERIOD, 3),  # all equal
        ([0.0, 0.0, 0.0], FALLBACK_PERIOD, 2),  # all zero
        ([1.13486e9, 1.13486e9, 1.13487e9, 1.13487e9], FALLBACK_PERIOD, 2),  # 6 digits:
        # median |Δt| is 0 (two of three differences)
        ([-0.4, -0.9, -1.3, 4294967294.0, 4294967293.6], 0.45, 3),  # decreasing, wrapping
        ([1.0, 2.0, 1.5, 4.0, 5.0], 1.0, 1),  # one step back: median |Δt| = 1.0
    ],
)
def test_degenerate_stamps_are_synthesised(stamps: list[float], period: float, bad: int) -> None:
    check = check_stamps(np.array(stamps))
    assert check.synthesised and check.non_increasing == bad
    assert check.period == pytest.approx(period, abs=1e-6)
    expected = stamps[0] + period * np.arange(len(stamps))
    np.testing.assert_allclose(check.stamps, expected, rtol=1e-12, atol=1e-6)
    assert np.all(np.diff(check.stamps) > 0)
    np.testing.assert_array_equal(check.original, stamps)


def _shuffle_laser_stamps(lines: list[str], seed: int) -> list[str]:
    """The same lines with the FLASER stamps (and logger stamps) permuted among scans."""
    rows = [i for i, line in enumerate(lines) if line.startswith("FLASER")]
    stamps = [lines[i].split()[int(lines[i].split()[1]) + 8] for i in rows]
    random.Random(seed).shuffle(stamps)
    out = list(lines)
    for i, t in zip(rows, stamps, strict=True):
        tok = out[i].split()
        n = int(tok[1])
        tok[n + 8] = t
        tok[n + 10] = t
        out[i] = " ".join(tok) + "\n"
    return out


def test_shuffled_stamps_give_the_same_run(tmp_path: Path) -> None:
    """A log whose stamps are shuffled is run in scan order: same ATE, a warning, valid TUM."""
    lines = intel_head(40)
    plain, shuffled = tmp_path / "plain.log", tmp_path / "shuffled.log"
    plain.write_text("".join(lines))
    shuffled.write_text("".join(_shuffle_laser_stamps(lines, 1)))
    cfg = PulslamConfig()
    noise = (0.05, 0.01, 0.05, 0.5)
    a = run_carmen_log(plain, tmp_path / "a", backend="gtsam", config=cfg, seed=0,
                       odom_noise=noise)
    with pytest.warns(StampWarning, match="do not increase"):
        b = run_carmen_log(shuffled, tmp_path / "b", backend="gtsam", config=cfg, seed=0,
                           odom_noise=noise)
    assert b["ate_rmse_m"] == a["ate_rmse_m"]
    assert b["stamps_synthesised"] and b["stamps_non_increasing"] > 0
    stamps, poses = read_tum(tmp_path / "b" / "trajectory.tum")
    assert np.all(np.diff(stamps) > 0)
    np.testing.assert_array_equal(poses, read_tum(tmp_path / "a" / "trajectory.tum")[1])
    rows = (tmp_path / "b" / "stamps.csv").read_text().splitlines()
    logged = [float(r.split(",")[1]) for r in rows[1:]]
    np.testing.assert_array_equal(logged, read_carmen(shuffled).times())
    assert json.loads((tmp_path / "b" / "summary.json").read_text())["stamps_period_s"] > 0


def test_cli_warns_once_on_stderr(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from pulslam.cli import main

    log = tmp_path / "shuffled.log"
    log.write_text("".join(_shuffle_laser_stamps(intel_head(30), 2)))
    main(["slam", "--log", str(log), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("pulslam: warning:") and "stamps.csv" in err[0]


@pytest.mark.parametrize(
    ("line", "field"),
    [
        ("FLASER 2 1.0 2.0 1e300 0 0 0 0 0 1.0 h 1.0\n", r"field x = 1e\+300"),
        ("FLASER 2 1.0 2.0 0 0 5e4 0 0 0 1.0 h 1.0\n", "field theta"),
        ("FLASER 2 1.0 2.0 0 0 0 0 -1e9 0 1.0 h 1.0\n", "field odom_y"),
        ("FLASER 2 1.0 2e6 0 0 0 0 0 0 1.0 h 1.0\n", "range r_2"),
        ("FLASER 2 1.0 2.0 0 0 0 0 0 0 1e20 h 1.0\n", "field timestamp"),
        ("ODOM 0 1e300 0 0 0 0 1.0 h 1.0\n", "ODOM field y"),
    ],
)
def test_absurd_values_are_refused(tmp_path: Path, line: str, field: str) -> None:
    path = tmp_path / "bad.log"
    path.write_text("ODOM 0 0 0 0 0 0 0.1 h 0.1\n" + line)
    with pytest.raises(DataFormatError, match=f"bad.log:2: .*{field}"):
        read_carmen(path)


def test_cli_absurd_pose_is_one_error_line(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    from pulslam.cli import main

    lines = intel_head(20)
    k = next(i for i, line in enumerate(lines) if line.startswith("FLASER"))
    tok = lines[k].split()
    tok[int(tok[1]) + 2] = "1e300"
    lines[k] = " ".join(tok) + "\n"
    log = tmp_path / "bad.log"
    log.write_text("".join(lines))
    with pytest.raises(SystemExit) as exc:
        main(["slam", "--log", str(log), "--out", str(tmp_path / "out")])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"bad.log:{k + 1}:" in err[0] and "field x" in err[0]
    assert "Traceback" not in err[0]

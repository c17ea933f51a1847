"""benchmarks/bench_slam_logs.py: one configuration on the bundled logs, recorded in its JSON."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_slam_logs.py"


def _bench():
    # Run as a script, the benchmark finds its sibling modules (provenance) on sys.path.
    if str(SCRIPT.parent) not in sys.path:
        sys.path.insert(0, str(SCRIPT.parent))
    spec = importlib.util.spec_from_file_location("bench_slam_logs", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_setting_runs_on_a_log_and_is_recorded(tmp_path: Path) -> None:
    out = tmp_path / "logs.json"
    _bench().main(["--logs", "seattle", "--json", str(out),
                   "--set", "slam.loop_closure.place_recognition=false"])
    data = json.loads(out.read_text())
    assert data["overrides"] == ["slam.loop_closure.place_recognition=false"]
    (row,) = data["logs"]
    assert row["log"] == "seattle" and row["scans"] == 241
    assert row["ate_m"] <= row["ate_bar_m"] and row["meets_bar"]


def test_a_bad_setting_is_one_line_and_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as stop:
        _bench().main(["--logs", "seattle", "--set", "slam.nope=1"])
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("bench_slam_logs: error: unknown config key 'slam.nope'")
    assert len(err.splitlines()) == 1



def test_a_log_file_of_ones_own_runs_under_its_name(tmp_path: Path) -> None:
    from tests.slam._logs import intel_head

    log = tmp_path / "mybuilding-corrected.log"
    log.write_text("".join(intel_head(120)))
    out = tmp_path / "mine.json"
    _bench().main(["--log-file", str(log), "--json", str(out)])
    (row,) = json.loads(out.read_text())["logs"]  # only the file: no bundled log with it
    assert row["log"] == "mybuilding" and row["scans"] == 120
    assert row["ate_m"] < row["odometry_ate_m"]


def test_log_runs_names_files_and_refuses_bad_ones(tmp_path: Path) -> None:
    from pulslam.errors import InvalidArgumentError

    bench = _bench()
    assert list(bench.log_runs(None, [])) == list(bench.LOGS)
    mine = tmp_path / "aces-corrected.log.gz"
    mine.write_bytes(b"")
    assert bench.log_runs(["seattle"], [mine]) == {"seattle": bench.LOGS["seattle"],
                                                  "aces": mine}
    with pytest.raises(InvalidArgumentError, match=r"nothere\.log: no such file"):
        bench.log_runs(None, [tmp_path / "nothere.log"])
    twin = tmp_path / "seattle.log"
    twin.write_bytes(b"")
    with pytest.raises(InvalidArgumentError, match="'seattle' is already in the run"):
        bench.log_runs(["seattle"], [twin])


def test_a_missing_log_file_is_one_line_and_exit_2(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as stop:
        _bench().main(["--log-file", str(tmp_path / "nothere.log")])
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "nothere.log: no such file" in err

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

"""``pulslam explore``: outputs, refusal to overwrite, bad input as one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pulslam.cli import main


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    try:
        main(argv)
        code = 0
    except SystemExit as exc:
        code = int(exc.code or 0)
    return code, capsys.readouterr().err


def test_explore_writes_metrics_and_map(two_rooms_world: str, tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    argv = ["explore", "--world", two_rooms_world, "--method", "frontier", "--backend",
            "oracle", "--seed", "3", "--max-time", "300", "--out", str(out)]
    code, err = _run(argv, capsys)
    assert code == 0, err
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["termination_reason"] == "finished" and metrics["finished_by_itself"]
    assert metrics["collisions"] == 0 and metrics["completeness"] >= 0.9
    assert metrics["method"] == "frontier" and metrics["seed"] == 3
    assert metrics["start"] == pytest.approx([0.8, 0.8, 0.0])
    assert 0 < metrics["time_s"] <= 300 and metrics["path_m"] > 1.0
    assert (out / "map.png").stat().st_size > 10_000
    # A second run into the same folder is refused without --force.
    code, err = _run(argv, capsys)
    assert code == 2 and "--force" in err


def test_explore_bad_input(two_rooms_world: str, tmp_path: Path,
                           capsys: pytest.CaptureFixture[str]) -> None:
    code, err = _run(["explore", "--world", two_rooms_world, "--method", "spiral",
                      "--out", str(tmp_path / "a")], capsys)
    assert code == 2 and "unknown exploration method 'spiral'" in err and "rrt" in err
    assert not (tmp_path / "a").exists()
    code, err = _run(["explore", "--world", two_rooms_world, "--backend", "oracle",
                      "--start", "3.0,0.4,0", "--out", str(tmp_path / "b")], capsys)
    assert code == 2 and err.startswith("pulslam: error:") and len(err.strip().splitlines()) == 1
    code, err = _run(["explore", "--world", two_rooms_world, "--start", "1,2",
                      "--out", str(tmp_path / "c")], capsys)
    assert code == 2 and "--start" in err

"""Trust: ``pulslam evaluate`` results folders under hostile edits, changed inputs, clashing
world names, user folders and a second writer.

A tiny evaluation (frontier on a 4 m room, oracle backend, 4 simulated seconds, 2 trials) is
run once; each test works on a copy.
"""

from __future__ import annotations

import json
import logging
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pulslam.cli import main
from pulslam.errors import ResultsError
from pulslam.evaluate import EvalSpec, evaluate, read_episodes

ROOM = """\
name: room
resolution: 0.05
bounds: {xmin: 0, ymin: 0, xmax: 4, ymax: 4, wall_thickness: 0.1}
circles: [{center: [2.0, 2.0], radius: 0.3}]
starts: [[0.8, 0.8, 0.0], [3.2, 3.2, 3.14]]
t_max: 60
"""


def _spec(world: Path, **changes: object) -> EvalSpec:
    base = dict(worlds=(str(world),), methods=("frontier",), trials=2, seed=1,
                backend="oracle", max_time=4.0)
    return EvalSpec(**{**base, **changes})  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """``(world file, results folder)`` of a finished 2-trial evaluation."""
    base = tmp_path_factory.mktemp("results")
    world = base / "room.yaml"
    world.write_text(ROOM)
    out = base / "out"
    evaluate(_spec(world), out)
    return world, out


@pytest.fixture
def copy(finished: tuple[Path, Path], tmp_path: Path) -> tuple[Path, Path]:
    """The shared world file (trial seeds derive from its path) and a copy of the results."""
    world, out = finished
    new_out = tmp_path / "out"
    shutil.copytree(out, new_out)
    return world, new_out


def _rows(out: Path) -> list[dict[str, object]]:
    return read_episodes(out / "episodes.csv")


def _without_wall(rows: list[dict[str, object]]) -> list[dict[str, object]]:
    return [{k: v for k, v in r.items() if k != "wall_seconds"} for r in rows]


def _npz(out: Path, trial: int) -> Path:
    return out / "episodes" / "room" / "frontier" / f"trial_{trial:03d}.npz"


# ------------------------------------------------------------------------ changed inputs (4)
def test_rerun_with_edited_config_content_is_refused(tmp_path: Path) -> None:
    world = tmp_path / "room.yaml"
    world.write_text(ROOM)
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text("sim:\n  robot:\n    max_linear_speed: 0.22\n")
    out = tmp_path / "out"
    evaluate(_spec(world, trials=1, config_path=str(cfg)), out)
    before = (out / "episodes.csv").read_bytes()
    cfg.write_text("sim:\n  robot:\n    max_linear_speed: 0.1\n")  # same path, other content
    with pytest.raises(ResultsError, match="other content of the config"):
        evaluate(_spec(world, trials=2, config_path=str(cfg)), out)
    with pytest.raises(ResultsError, match="other content of the config"):
        evaluate(_spec(world, trials=1, config_path=str(cfg)), out)
    assert (out / "episodes.csv").read_bytes() == before


def test_rerun_with_a_rewritten_world_file_is_refused(copy: tuple[Path, Path]) -> None:
    world, out = copy
    before = (out / "episodes.csv").read_bytes()
    world.write_text(ROOM.replace("radius: 0.3", "radius: 0.6"))
    try:
        with pytest.raises(ResultsError, match="other content of world"):
            evaluate(_spec(world), out)
    finally:
        world.write_text(ROOM)  # restored: the folder is usable again, nothing re-runs
    assert (out / "episodes.csv").read_bytes() == before
    assert _without_wall(evaluate(_spec(world), out)) == _without_wall(_rows(out))


# ------------------------------------------------------------------- same file name twice (5)
def test_two_worlds_with_one_file_name_keep_their_own_episodes(tmp_path: Path) -> None:
    a, b = tmp_path / "A" / "w.yaml", tmp_path / "B" / "w.yaml"
    a.parent.mkdir()
    b.parent.mkdir()
    a.write_text(ROOM)
    b.write_text(ROOM.replace("xmax: 4", "xmax: 5"))
    out = tmp_path / "out"
    spec = EvalSpec(worlds=(str(a), str(b)), methods=("frontier",), trials=1, seed=1,
                    backend="oracle", max_time=1.0)
    rows = evaluate(spec, out)
    from pulslam.evaluate import load_episode_arrays, world_labels

    labels = world_labels(spec.worlds)
    assert len(set(labels.values())) == 2 and all(v.startswith("w-") for v in labels.values())
    grids = [load_episode_arrays(out, w, "frontier", 0, spec.worlds)["grid_state"]
             for w in spec.worlds]
    assert {r["world"] for r in rows} == {str(a), str(b)}
    assert grids[0].shape != grids[1].shape or not np.array_equal(grids[0], grids[1])
    for label in labels.values():
        assert (out / "episodes" / label / "frontier" / "trial_000.npz").is_file()
        assert (out / f"completeness_vs_time_{label}.png").is_file()
    table = (out / "table.md").read_text()
    assert all(f"| {label} |" in table for label in labels.values())


# ----------------------------------------------------------------- user folders, --force (6)
def test_evaluate_refuses_a_folder_of_user_files(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    world = tmp_path / "room.yaml"
    world.write_text(ROOM)
    user = tmp_path / "user"
    user.mkdir()
    (user / "table.md").write_text("my notes\n")
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(["evaluate", "--worlds", str(world), "--methods", "frontier", "--trials", "1",
              "--backend", "oracle", "--max-time", "2", "--jobs", "1", "--out", str(user)])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not empty (table.md)" in err[0] and "--force" in err[0]
    assert sorted(p.name for p in user.iterdir()) == ["table.md"]
    assert (user / "table.md").read_text() == "my notes\n"


# ------------------------------------------------------------------------- a second run (7)
def test_second_evaluation_on_one_folder_is_refused_naming_the_holder(
    copy: tuple[Path, Path]
) -> None:
    from pulslam.outputs import LOCK_FILE

    world, out = copy
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (out / LOCK_FILE).write_text(json.dumps({"pid": holder.pid, "host": socket.gethostname(),
                                                 "started": "2026-12-17T12:00:00+00:00"}))
        with pytest.raises(ResultsError, match=rf"in use by process {holder.pid}"):
            evaluate(_spec(world, trials=3), out)
        assert len(_rows(out)) == 2
    finally:
        holder.kill()
        holder.wait()
    assert len(evaluate(_spec(world), out)) == 2  # the holder is gone: the lock is taken over
    assert not (out / LOCK_FILE).exists()


def test_the_lock_is_held_while_episodes_run(tmp_path: Path) -> None:
    from pulslam.outputs import LOCK_FILE

    world = tmp_path / "room.yaml"
    world.write_text(ROOM)
    seen = []

    def progress(row: dict[str, object], done: int, total: int) -> None:
        seen.append(json.loads((tmp_path / "out" / LOCK_FILE).read_text())["pid"])

    import os

    evaluate(_spec(world, trials=1), tmp_path / "out", progress=progress)
    assert seen == [os.getpid()]


# -------------------------------------------------------------- damaged results folder (15)
@pytest.mark.parametrize("damage", ["trial-not-a-number", "trial-out-of-range",
                                    "unknown-world", "truncated-npz", "object-npz",
                                    "npz-missing-arrays", "duplicate-row"])
def test_damaged_episodes_are_named_and_run_again(
    copy: tuple[Path, Path], damage: str, caplog: pytest.LogCaptureFixture
) -> None:
    world, out = copy
    good = _without_wall(_rows(out))
    csv_path = out / "episodes.csv"
    lines = csv_path.read_text().splitlines()
    marker = out.parent / "pwned"
    if damage == "trial-not-a-number":
        lines[2] = lines[2].replace(",1,", ",one,", 1)
        named = "episodes.csv: line 3"
    elif damage == "trial-out-of-range":
        lines.append(lines[2].replace(",1,", ",7,", 1))
        named = "does not hold"
    elif damage == "unknown-world":
        lines.append(lines[2].replace(str(world), "elsewhere.yaml", 1))
        named = "does not hold"
    elif damage == "duplicate-row":
        lines.append(lines[2])
        named = "appears twice"
    elif damage == "truncated-npz":
        data = _npz(out, 1).read_bytes()
        _npz(out, 1).write_bytes(data[: len(data) // 2])
        named = "trial_001.npz"
    elif damage == "object-npz":
        class _Payload:
            def __reduce__(self) -> tuple[object, tuple[str, str]]:
                return (open, (str(marker), "w"))

        evil = np.empty(1, dtype=object)
        evil[0] = _Payload()
        with _npz(out, 1).open("wb") as handle:
            np.savez(handle, curve=evil)
        named = "trial_001.npz"
    else:
        with _npz(out, 1).open("wb") as handle:
            np.savez(handle, curve=np.zeros((2, 3)))
        named = "lacks"
    csv_path.write_text("\n".join(lines) + "\n")
    with caplog.at_level(logging.WARNING, logger="pulslam.evaluation.results"):
        rows = evaluate(_spec(world), out)
    assert named in caplog.text and "runs again" in caplog.text
    assert _without_wall(rows) == good  # the re-run episode is the same seeded episode
    assert _without_wall(_rows(out)) == good
    assert not marker.exists()


@pytest.mark.parametrize(("content", "fragment"), [
    pytest.param(b"[1, 2, 3]", "expected a JSON object", id="json-list"),
    pytest.param(b"\xff\xfe{}", "not UTF-8", id="not-utf8"),
    pytest.param(b"{", "not valid JSON", id="truncated"),
    pytest.param(b"[" * 100_000, "not valid JSON", id="deeply-nested"),
])
def test_broken_run_json_is_one_line(copy: tuple[Path, Path], content: bytes, fragment: str,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    world, out = copy
    (out / "run.json").write_bytes(content)
    before = (out / "episodes.csv").read_bytes()
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(["evaluate", "--worlds", str(world), "--methods", "frontier", "--trials", "2",
              "--seed", "1", "--backend", "oracle", "--max-time", "4", "--jobs", "1",
              "--out", str(out)])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "run.json" in err[0] and fragment in err[0]
    assert (out / "episodes.csv").read_bytes() == before


def test_episodes_csv_not_utf8_is_one_line(copy: tuple[Path, Path]) -> None:
    world, out = copy
    (out / "episodes.csv").write_bytes(b"\xff\xfe" + (out / "episodes.csv").read_bytes())
    with pytest.raises(ResultsError, match=r"episodes\.csv: not UTF-8"):
        evaluate(_spec(world), out)


# ---------------------------------------------------------------------------- arguments (16)
@pytest.mark.parametrize(("args", "fragment"), [
    pytest.param(["--seed", "-1"], "--seed: ", id="seed-negative"),
    pytest.param(["--trials", "0"], "--trials: ", id="trials-zero"),
    pytest.param(["--max-time", "inf"], "--max-time: ", id="max-time-inf"),
    pytest.param(["--jobs", "0"], "--jobs: ", id="jobs-zero"),
    pytest.param(["--worlds", "env1,env1"], "--worlds: ", id="world-twice"),
])
def test_bad_evaluate_arguments_name_the_flag(args: list[str], fragment: str, tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    capsys.readouterr()
    argv = ["evaluate", "--methods", "frontier", "--worlds", "env1", "--backend", "oracle",
            "--out", str(tmp_path / "o"), *args]
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0], err
    assert not (tmp_path / "o").exists()

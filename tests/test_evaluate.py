"""The evaluation harness: files, determinism across --jobs, resume, representative trial."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from pulslam.errors import CheckpointError, InvalidArgumentError, ResultsError, UnknownNameError
from pulslam.evaluate import (
    EPISODE_COLUMNS,
    EvalSpec,
    evaluate,
    make_tasks,
    read_episodes,
    representative_trial,
    trial_seed,
)

TINY = EvalSpec(
    worlds=("env1",), methods=("frontier", "rrt"), trials=2, seed=3, backend="oracle",
    max_time=8.0,
)


def _table_rows(path: Path) -> list[dict[str, str]]:
    with path.open() as handle:
        return list(csv.DictReader(handle))


def _without_wall(rows: list[dict[str, object]]) -> list[dict[str, object]]:
    return [{k: v for k, v in r.items() if k != "wall_seconds"} for r in rows]


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[dict[str, object]]]:
    out = tmp_path_factory.mktemp("eval") / "jobs1"
    rows = evaluate(TINY, out, jobs=1)
    return out, rows


def test_tiny_evaluation_writes_every_file(tiny_run: tuple[Path, list[dict[str, object]]]) -> None:
    out, rows = tiny_run
    for name in ("run.json", "episodes.csv", "table.md", "table.csv",
                 "completeness_vs_time_env1.png", "completeness_vs_path_env1.png",
                 "trajectories_env1.png"):
        assert (out / name).is_file(), name
    with (out / "episodes.csv").open() as handle:
        header = next(csv.reader(handle))
    assert tuple(header) == EPISODE_COLUMNS
    assert [(r["method"], r["trial"]) for r in rows] == [
        ("frontier", 0), ("frontier", 1), ("rrt", 0), ("rrt", 1)
    ]
    for r in rows:
        assert r["time_s"] == pytest.approx(8.0)  # 40 steps of 0.2 s, then the time cap
        assert r["termination_reason"] == "timeout"
        assert r["steps"] == 40
        assert 0.0 < r["completeness"] <= 1.0
    table = _table_rows(out / "table.csv")
    assert [t["method"] for t in table] == ["frontier", "rrt"]
    frontier = [r for r in rows if r["method"] == "frontier"]
    assert float(table[0]["path_mean"]) == pytest.approx(
        np.mean([r["path_m"] for r in frontier]), rel=1e-5
    )
    md = (out / "table.md").read_text()
    assert "| env1 | Frontier |" in md and "**" in md


def test_same_seed_same_trial_across_methods() -> None:
    tasks = make_tasks(TINY)
    by_trial = {}
    for t in tasks:
        by_trial.setdefault(t.trial, set()).add(t.seed)
    assert all(len(seeds) == 1 for seeds in by_trial.values())
    assert by_trial == {0: {3}, 1: {4}}  # trial i has seed base + i
    assert trial_seed(3, 0) == 3 and trial_seed(3, 5) == 8


def test_jobs_two_equals_jobs_one(
    tiny_run: tuple[Path, list[dict[str, object]]], tmp_path: Path
) -> None:
    out1, rows1 = tiny_run
    rows2 = evaluate(TINY, tmp_path / "jobs2", jobs=2)
    assert _without_wall(rows2) == _without_wall(rows1)
    assert (tmp_path / "jobs2" / "table.csv").read_text() == (out1 / "table.csv").read_text()


def test_rerun_skips_finished_episodes(
    tiny_run: tuple[Path, list[dict[str, object]]], tmp_path: Path
) -> None:
    out, rows = tiny_run
    # Simulate an interrupted run: copy the results, drop one episode's row.
    import shutil

    partial = tmp_path / "partial"
    shutil.copytree(out, partial)
    kept = [r for r in read_episodes(partial / "episodes.csv")
            if not (r["method"] == "rrt" and r["trial"] == 1)]
    from pulslam.evaluate import write_episodes

    write_episodes(partial / "episodes.csv", kept, TINY)
    ran: list[tuple[str, int]] = []
    rows2 = evaluate(TINY, partial, jobs=1,
                     progress=lambda r, done, total: ran.append((r["method"], r["trial"])))
    assert ran == [("rrt", 1)]
    assert _without_wall(rows2) == _without_wall(rows)
    # A complete folder re-runs nothing.
    ran.clear()
    evaluate(TINY, partial, jobs=1, progress=lambda r, d, t: ran.append((r["method"], 0)))
    assert ran == []


def test_folder_with_other_arguments_is_refused(
    tiny_run: tuple[Path, list[dict[str, object]]]
) -> None:
    out, _ = tiny_run
    other = EvalSpec(**{**TINY.__dict__, "trials": 3})
    with pytest.raises(ResultsError, match="trials"):
        evaluate(other, out, jobs=1)


def test_folder_made_with_other_policy_weights_or_config_is_refused(tmp_path: Path) -> None:
    import shutil

    import yaml

    from pulslam.explore.policy import POLICIES_DIR

    folder = tmp_path / "policy"
    shutil.copytree(POLICIES_DIR / "baseline", folder)
    spec = EvalSpec(worlds=("env1",), methods=("dasl",), trials=1, seed=0, backend="oracle",
                    max_time=1.0, policy_paths={"dasl": str(folder)})
    out = tmp_path / "eval"
    first = evaluate(spec, out, jobs=1)
    assert evaluate(spec, out, jobs=1) == first  # same weights and config: resumed, not refused
    # the same path, other weights (a retrained policy): refused, nothing rewritten
    before = (out / "episodes.csv").read_bytes()
    shutil.copy(POLICIES_DIR / "full-literal" / "model.zip", folder / "model.zip")
    with pytest.raises(ResultsError, match="policy_digests"):
        evaluate(spec, out, jobs=1)
    assert (out / "episodes.csv").read_bytes() == before
    # the original weights but another LSD stop in its config: refused too
    shutil.copy(POLICIES_DIR / "baseline" / "model.zip", folder / "model.zip")
    cfg = yaml.safe_load((folder / "config.yaml").read_text())
    cfg["lsd"]["window"] = 10.0
    (folder / "config.yaml").write_text(yaml.safe_dump(cfg))
    with pytest.raises(ResultsError, match="policy_digests"):
        evaluate(spec, out, jobs=1)


def test_representative_trial_is_closest_to_mean() -> None:
    rows = [
        {"trial": 0, "time_s": 100.0, "path_m": 10.0, "completeness": 0.90},
        {"trial": 1, "time_s": 200.0, "path_m": 20.0, "completeness": 0.95},
        {"trial": 2, "time_s": 300.0, "path_m": 30.0, "completeness": 1.00},
    ]
    assert representative_trial(rows)["trial"] == 1
    # Zero-spread metrics are ignored; trial 0 is nearer the mean time (190) than trial 1.
    rows = [
        {"trial": 0, "time_s": 180.0, "path_m": 10.0, "completeness": 1.0},
        {"trial": 1, "time_s": 100.0, "path_m": 10.0, "completeness": 1.0},
        {"trial": 2, "time_s": 290.0, "path_m": 10.0, "completeness": 1.0},
    ]
    assert representative_trial(rows)["trial"] == 0


@pytest.mark.parametrize(
    ("changes", "error", "match"),
    [
        ({"worlds": ("no_such_world",)}, UnknownNameError, "no_such_world"),
        ({"methods": ("frontier", "teleport")}, UnknownNameError, "teleport"),
        ({"trials": 0}, InvalidArgumentError, "trials"),
        ({"max_time": -1.0}, InvalidArgumentError, "^max_time: "),
        ({"max_time": float("nan")}, InvalidArgumentError, "^max_time: "),
        ({"seed": -1}, InvalidArgumentError, "^seed: .* got -1"),
        ({"seed": True}, InvalidArgumentError, "^seed: "),
        ({"trials": 2.5}, InvalidArgumentError, "^trials: "),
        ({"methods": ("pul",), "policy_paths": {"pul": "/nonexistent/model.zip"}},
         CheckpointError, "model"),
    ],
)
def test_bad_arguments(changes: dict[str, object], error: type[Exception], match: str,
                       tmp_path: Path) -> None:
    spec = EvalSpec(**{**TINY.__dict__, **changes})
    with pytest.raises(error, match=match):
        evaluate(spec, tmp_path / "out", jobs=1)
    assert not (tmp_path / "out").exists()  # inputs are checked before the folder is made


def test_unreadable_policy_file_is_refused(tmp_path: Path) -> None:
    bad = tmp_path / "model.zip"
    bad.write_bytes(b"not a zip")
    (tmp_path / "config.yaml").write_text("{}\n")
    spec = EvalSpec(**{**TINY.__dict__, "methods": ("pul",), "policy_paths": {"pul": str(bad)}})
    with pytest.raises(CheckpointError, match="zip"):
        evaluate(spec, tmp_path / "out", jobs=1)


@pytest.mark.ray
def test_ray_executor_writes_the_same_table(
    tiny_run: tuple[Path, list[dict[str, object]]], tmp_path: Path
) -> None:
    pytest.importorskip("ray", reason="optional extra: pip install 'pulslam[ray]'")
    out1, rows1 = tiny_run
    rows = evaluate(TINY, tmp_path / "ray", jobs=2, executor="ray")
    assert _without_wall(rows) == _without_wall(rows1)
    assert (tmp_path / "ray" / "table.csv").read_text() == (out1 / "table.csv").read_text()


def test_table_bolds_time_and_path_only_among_collision_free_methods() -> None:
    from pulslam.evaluate import Summary, format_table_md

    spec = EvalSpec(worlds=("env2",), methods=("frontier", "pul"), trials=2)
    fast_crash = Summary("env2", "pul", 2, 30.0, 0.0, 6.0, 0.0, 55.0, 0.0, 2, 0)
    slow_safe = Summary("env2", "frontier", 2, 220.0, 5.0, 38.0, 1.0, 99.7, 0.1, 0, 2)
    md = format_table_md([slow_safe, fast_crash], spec)
    rows = {line.split(" | ")[1]: line for line in md.splitlines() if line.startswith("| env2")}
    assert "**220.00 ± 5.00**" in rows["Frontier"] and "**38.00 ± 1.00**" in rows["Frontier"]
    assert "**99.70 ± 0.10**" in rows["Frontier"]
    assert "**" not in rows["Ours (PUL)"]
    assert "| 322.14 | 50.19 | 99.30 |" in rows["Frontier"]  # the paper's values alongside

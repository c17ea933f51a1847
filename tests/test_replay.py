"""Every evaluation row replays exactly with ``pulslam explore`` (its ``command`` column)."""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import pytest

from pulslam.cli import main
from pulslam.evaluate import EvalSpec, evaluate, trial_start
from pulslam.sims import load_world

TWO_STARTS = """
name: two_starts
description: a 3 m x 2.5 m room with a pillar and two start poses
resolution: 0.02
bounds: {xmin: 0.0, ymin: 0.0, xmax: 3.0, ymax: 2.5, wall_thickness: 0.1}
circles:
  - {center: [1.5, 1.3], radius: 0.2}
starts:
  - [0.6, 0.6, 0.0]
  - [2.4, 1.9, 3.0]
t_max: 100.0
"""

COMPARED = ("time_s", "path_m", "completeness", "completeness_free", "coverage", "collisions",
            "steps", "termination_reason")


@pytest.fixture(scope="module")
def evaluated(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[dict[str, object]]]:
    root = tmp_path_factory.mktemp("replay")
    world = root / "two_starts.yaml"
    world.write_text(TWO_STARTS)
    spec = EvalSpec(worlds=(str(world),), methods=("frontier", "pul"), trials=2, seed=4,
                    backend="gtsam", max_time=6.0)
    rows = evaluate(spec, root / "eval", jobs=1)
    return root, rows


def test_trial_seeds_are_base_plus_trial_and_pick_the_start(
        evaluated: tuple[Path, list[dict[str, object]]]) -> None:
    root, rows = evaluated
    assert [(r["method"], r["trial"], r["seed"]) for r in rows] == [
        ("frontier", 0, 4), ("frontier", 1, 5), ("pul", 0, 4), ("pul", 1, 5)]
    world = load_world(str(root / "two_starts.yaml"))
    assert trial_start(world, 4) == pytest.approx([0.6, 0.6, 0.0])  # seed 4 → start 4 mod 2
    assert trial_start(world, 5) == pytest.approx([2.4, 1.9, 3.0])
    run = json.loads((root / "eval" / "run.json").read_text())
    assert run["trial_seeds"] == "seed+trial"


@pytest.mark.parametrize("method", ["frontier", "pul"])
def test_explore_with_a_trials_seed_gives_its_numbers(
        method: str, evaluated: tuple[Path, list[dict[str, object]]], tmp_path: Path) -> None:
    _, rows = evaluated
    for row in (r for r in rows if r["method"] == method):
        argv = shlex.split(str(row["command"]))
        assert argv[:2] == ["pulslam", "explore"]
        assert argv[argv.index("--seed") + 1] == str(row["seed"])
        assert "--start" not in argv  # the seed alone decides the start pose
        out = tmp_path / f"trial{row['trial']}"
        argv[argv.index("--out") + 1] = str(out)
        main(argv[1:])
        metrics = json.loads((out / "metrics.json").read_text())
        assert row["path_m"] > 0.05  # the robot moved: a real episode, not a no-op
        assert {k: metrics[k] for k in COMPARED} == {k: row[k] for k in COMPARED}
        assert metrics["ate_rmse"] == pytest.approx(row["ate_m"], rel=0, abs=1e-12)
        assert metrics["start"] == pytest.approx(
            [0.6, 0.6, 0.0] if row["seed"] % 2 == 0 else [2.4, 1.9, 3.0])


def test_explore_records_digests_and_its_own_command(tmp_path: Path) -> None:
    from pulslam.config import load_config
    from pulslam.evaluation.results import policy_digest
    from pulslam.provenance import config_digest

    out = tmp_path / "e"
    main(["explore", "--world", "env1", "--method", "pul", "--backend", "oracle", "--seed", "2",
          "--max-time", "2", "--set", "sim.lidar.range_max=3.0", "--out", str(out)])
    metrics = json.loads((out / "metrics.json").read_text())
    config = load_config(None, ("sim.lidar.range_max=3.0",))
    assert metrics["policy"] == "pul"
    assert metrics["policy_digest"] == policy_digest("pul")
    assert len(metrics["policy_digest"]) == 64
    assert metrics["config_digest"] == config_digest(config)
    assert metrics["config_digest"] != config_digest(load_config(None, ()))
    assert shlex.split(metrics["command"]) == [
        "pulslam", "explore", "--world", "env1", "--method", "pul", "--seed", "2",
        "--max-time", "2.0", "--backend", "oracle", "--set", "sim.lidar.range_max=3.0",
        "--out", str(out)]
    frontier = tmp_path / "f"
    main(["explore", "--world", "env1", "--backend", "oracle", "--max-time", "1",
          "--out", str(frontier)])
    assert json.loads((frontier / "metrics.json").read_text())["policy_digest"] is None

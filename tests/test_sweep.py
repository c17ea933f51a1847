"""Sweeps of tiny real PPO runs (oracle SLAM, 128 steps): run folders, summary, resumption,
failures, a killed sweep, and the local and Ray executors giving bit-identical runs."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pulslam.errors import ResultsError
from pulslam.sweep import run_sweep
from pulslam.train import train

TINY_SET = {"train.n_steps": 64, "train.n_epochs": 1, "train.checkpoint_every": 64,
            "train.eval_every": 64, "train.eval_episodes": 1, "train.eval_max_steps": 10}
TINY_OVERRIDES = [f"{k}={v}" for k, v in TINY_SET.items()]
TIMING = ("wall_seconds", "train_seconds", "steps_per_second")


def _spec_text(axes: str, extra: str = "") -> str:
    sets = ", ".join(f"{k}: {v}" for k, v in TINY_SET.items())
    world = "" if "world:" in axes else "  world: env1\n"
    return (f"{extra}fixed:\n  backend: oracle\n{world}  n_envs: 1\n"
            f"  timesteps: 128\n  set: {{{sets}}}\naxes:\n{axes}")


GRID_AXES = "  variant: [baseline, full]\n  seed: [0, 1]\n"
CELLS = ["variant-baseline__seed-0", "variant-baseline__seed-1", "variant-full__seed-0",
         "variant-full__seed-1"]


def _summary(out: Path) -> list[dict[str, str]]:
    with (out / "summary.csv").open() as handle:
        return list(csv.DictReader(handle))


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The 2 × 2 grid run with the local executor: (spec file, sweep folder)."""
    root = tmp_path_factory.mktemp("sweep")
    spec = root / "grid.yaml"
    spec.write_text(_spec_text(GRID_AXES))
    result = run_sweep(spec, root / "local", executor="local", max_parallel=2)
    assert result.statuses == dict.fromkeys(CELLS, "finished")
    assert sorted(result.ran) == CELLS and result.skipped == []
    return spec, root / "local"


def test_each_cell_is_the_run_folder_pulslam_train_writes(
    local_sweep: tuple[Path, Path], tmp_path: Path
) -> None:
    _, out = local_sweep
    cell = out / "variant-full__seed-1"
    direct = tmp_path / "direct"
    train(direct, "full", world="env1", backend="oracle", timesteps=128, seed=1, n_envs=1,
          overrides=TINY_OVERRIDES)
    names = {p.name for p in direct.iterdir()} | {"training.png"}  # the CLI adds the figure
    assert {p.name for p in cell.iterdir()} == names
    for name in ("episodes.csv", "evaluations.csv", "config.yaml"):
        assert (cell / name).read_bytes() == (direct / name).read_bytes(), name
    run, ref = (json.loads((d / "run.json").read_text()) for d in (cell, direct))
    for key in ("variant", "world", "backend", "seed", "n_envs", "config"):
        assert run[key] == ref[key], key
    assert json.loads((cell / "model.json").read_text())["timestep"] == 128


def test_summary_has_one_row_per_cell_with_the_run_folders_numbers(
    local_sweep: tuple[Path, Path]
) -> None:
    _, out = local_sweep
    rows = _summary(out)
    assert [r["cell"] for r in rows] == CELLS
    for row in rows:
        with (out / row["cell"] / "evaluations.csv").open() as handle:
            evals = list(csv.DictReader(handle))
        assert [int(e["timestep"]) for e in evals] == [64, 128]
        best = max(evals, key=lambda e: (-int(e["collisions"]), float(e["mean_completeness"]),
                                         int(e["timestep"])))
        assert row["status"] == "finished" and row["timesteps"] == "128"
        assert row["variant"] in ("baseline", "full") and row["seed"] in ("0", "1")
        assert float(row["final_mean_completeness"]) == float(evals[-1]["mean_completeness"])
        assert row["final_timestep"] == "128"
        assert float(row["best_mean_completeness"]) == float(best["mean_completeness"])
        assert row["best_timestep"] == best["timestep"]
        episodes = (out / row["cell"] / "episodes.csv").read_text().strip().splitlines()
        assert int(row["episodes"]) == len(episodes) - 1
        assert float(row["wall_seconds"]) > float(row["train_seconds"]) > 0
        assert float(row["steps_per_second"]) == pytest.approx(
            128 / float(row["train_seconds"]), rel=0.01)
    record = json.loads((out / "sweep.json").read_text())
    assert record["axes"] == ["variant", "seed"]
    assert [a["mode"] for a in record["cells"][CELLS[0]]["attempts"]] == ["new"]


def test_rerun_skips_finished_cells_and_a_different_spec_needs_force(
    local_sweep: tuple[Path, Path], tmp_path: Path
) -> None:
    spec, out = local_sweep
    before = {c: (out / c / "model.zip").read_bytes() for c in CELLS}
    again = run_sweep(spec, out)
    assert again.ran == [] and again.skipped == CELLS
    assert {c: (out / c / "model.zip").read_bytes() for c in CELLS} == before

    other = tmp_path / "other.yaml"
    other.write_text(_spec_text(GRID_AXES, extra="description: same cells, new words\n"))
    with pytest.raises(ResultsError, match="different spec"):
        run_sweep(other, out)
    adopted = run_sweep(other, out, force=True)  # the cells' settings did not change: kept
    assert adopted.ran == [] and adopted.skipped == CELLS
    assert json.loads((out / "sweep.json").read_text())["spec_file"] == str(other)


def test_failed_cell_is_recorded_and_a_checkpointed_cell_resumes(tmp_path: Path) -> None:
    spec = tmp_path / "mixed.yaml"
    spec.write_text(_spec_text("  variant: [full]\n  world: [env1, no_such_world]\n"))
    out = tmp_path / "mixed"
    # A cell killed after its checkpoint at 64 steps: a run of 64 without its final model.
    cell = out / "variant-full__world-env1"
    train(cell, "full", world="env1", backend="oracle", timesteps=64, seed=None, n_envs=1,
          overrides=TINY_OVERRIDES)
    for name in ("model.zip", "model.json"):
        (cell / name).unlink()
    (out / "sweep.json").write_text("{}")  # as if the sweep had started here
    with pytest.raises(ResultsError, match="lacks the 'cells'"):
        run_sweep(spec, out)
    (out / "sweep.json").unlink()
    result = run_sweep(spec, out, force=True, max_parallel=2)

    assert result.statuses == {"variant-full__world-env1": "finished",
                               "variant-full__world-no_such_world": "failed"}
    record = json.loads((out / "sweep.json").read_text())
    failed = record["cells"]["variant-full__world-no_such_world"]
    assert "no_such_world" in failed["error"] and failed["error"].count("\n") == 0
    assert "Traceback" in (out / "logs" / "variant-full__world-no_such_world.log").read_text()
    resumed = record["cells"]["variant-full__world-env1"]["attempts"]
    assert [(a["mode"], a["start_timestep"], a["timesteps"]) for a in resumed] == [
        ("resume", 64, 128)]
    run = json.loads((cell / "run.json").read_text())
    assert [r["timestep"] for r in run["resumes"]] == [64]
    rows = {r["cell"]: r for r in _summary(out)}
    assert rows["variant-full__world-no_such_world"]["status"] == "failed"
    assert rows["variant-full__world-env1"]["timesteps"] == "128"

    again = run_sweep(spec, out)  # the failed cell is retried, the finished one skipped
    assert again.ran == ["variant-full__world-no_such_world"]
    assert again.skipped == ["variant-full__world-env1"]


def test_killed_sweep_reruns_only_unfinished_cells(tmp_path: Path) -> None:
    spec = tmp_path / "seeds.yaml"
    spec.write_text(_spec_text("  variant: [baseline]\n  seed: [0, 1]\n"))
    out = tmp_path / "seeds"
    cells = [f"variant-baseline__seed-{k}" for k in range(2)]
    root = str(Path(__file__).resolve().parents[1])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([root, *sys.path]))
    proc = subprocess.Popen(
        [sys.executable, "-c", "from pulslam.cli import main; main()", "sweep", str(spec),
         "--out", str(out), "--max-parallel", "1"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    first = out / cells[0] / "model.json"
    deadline = time.monotonic() + 120
    while not first.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert first.exists(), "the first cell did not finish in time"
    time.sleep(1.5)  # the orphaned cell process notices its sweep is gone and exits
    finished = [c for c in cells if (out / c / "model.json").exists()]
    assert finished == [cells[0]]
    kept = first.read_bytes()

    result = run_sweep(spec, out)
    assert result.skipped == [cells[0]] and result.ran == cells[1:]
    assert result.statuses == dict.fromkeys(cells, "finished")
    assert first.read_bytes() == kept
    record = json.loads((out / "sweep.json").read_text())
    assert len(record["cells"][cells[0]]["attempts"]) <= 1  # never trained again


@pytest.mark.ray
def test_ray_executor_gives_the_same_run_folders_and_numbers(
    local_sweep: tuple[Path, Path], tmp_path: Path
) -> None:
    ray = pytest.importorskip("ray", reason="optional extra: pip install 'pulslam[ray]'")
    import torch
    from stable_baselines3 import PPO

    spec, local = local_sweep
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        result = run_sweep(spec, tmp_path / "ray", executor="ray")
    finally:
        ray.shutdown()
    out = tmp_path / "ray"
    assert result.statuses == dict.fromkeys(CELLS, "finished")
    for cell in CELLS:
        assert ({p.name for p in (out / cell).iterdir()}
                == {p.name for p in (local / cell).iterdir()})
        for name in ("episodes.csv", "evaluations.csv", "config.yaml"):
            assert (out / cell / name).read_bytes() == (local / cell / name).read_bytes()
        a = PPO.load(out / cell / "model.zip", device="cpu").policy.state_dict()
        b = PPO.load(local / cell / "model.zip", device="cpu").policy.state_dict()
        assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    strip = [{k: v for k, v in r.items() if k not in TIMING} for r in _summary(out)]
    assert strip == [{k: v for k, v in r.items() if k not in TIMING} for r in _summary(local)]


def test_runs_group_by_axis_setting_or_config_key_and_plot_with_a_band(
    local_sweep: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from pulslam.cli import main
    from pulslam.errors import InvalidArgumentError
    from pulslam.sweep.groups import group_runs

    _, out = local_sweep
    by_variant = group_runs([out], "variant")
    assert {k: [p.name for p in v] for k, v in by_variant.items()} == {
        "baseline": CELLS[:2], "full": CELLS[2:]}
    assert {k: len(v) for k, v in group_runs([out], "reward.kind").items()} == {
        "dasl": 2, "pur": 2}
    # plain run folders group by their run.json
    assert list(group_runs([out / CELLS[0], out / CELLS[3]], "seed")) == ["0", "1"]
    with pytest.raises(InvalidArgumentError, match="group key 'nope'"):
        group_runs([out], "nope")

    main(["plot-training", str(out), "--group-by", "variant", "--window", "1", "--force"])
    figure = out / "training_by_variant.png"
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    main(["plot-training", str(out), "--group-by", "seed", "--band", "minmax",
          "--out", str(tmp_path / "seeds.png")])
    assert (tmp_path / "seeds.png").stat().st_size > 10_000
    with pytest.raises(SystemExit) as exc:
        main(["plot-training", str(out), "--group-by", "seed", "--band", "wide",
              "--out", str(tmp_path / "bad.png")])
    assert exc.value.code == 2 and "band 'wide'" in capsys.readouterr().err


def test_ctrl_c_checkpoints_running_cells_and_starts_no_more(tmp_path: Path) -> None:
    from pulslam.sweep.cell import cell_mode

    spec = tmp_path / "long.yaml"
    spec.write_text(_spec_text("  variant: [baseline]\n  seed: [0, 1]\n").replace(
        "timesteps: 128", "timesteps: 100000"))
    out = tmp_path / "long"
    cells = ["variant-baseline__seed-0", "variant-baseline__seed-1"]
    root = str(Path(__file__).resolve().parents[1])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([root, *sys.path]))
    proc = subprocess.Popen(
        [sys.executable, "-c", "from pulslam.cli import main; main()", "sweep", str(spec),
         "--out", str(out), "--max-parallel", "1"],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    latest = out / cells[0] / "checkpoints" / "latest.json"

    def checkpointed() -> int:  # timestep of the cell's newest checkpoint (0 at the start)
        try:
            return int(json.loads(latest.read_text())["timestep"])
        except (OSError, ValueError, KeyError):
            return 0

    deadline = time.monotonic() + 180
    while checkpointed() < 64 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)  # to the sweep only, as `kill -INT` would
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    record = json.loads((out / "sweep.json").read_text())
    first = record["cells"][cells[0]]
    assert first["status"] == "interrupted" and first["attempts"][0]["status"] == "interrupted"
    stopped_at = first["attempts"][0]["timesteps"]
    assert 64 <= stopped_at < 100000
    assert json.loads(latest.read_text())["timestep"] == stopped_at  # train's interrupt save
    assert cell_mode(out / cells[0]) == "resume"
    assert record["cells"][cells[1]]["status"] == "pending" and not (out / cells[1]).exists()

"""PPO training runs on the real environment with tiny settings (n_steps 64, one env, oracle)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from stable_baselines3 import PPO

from pulslam.cli import main
from pulslam.errors import CheckpointError, ConfigError, InvalidArgumentError, UnknownNameError
from pulslam.train import train
from pulslam.training.episodes import COLUMNS, read_episodes
from pulslam.training.evaluation import read_evaluations

TINY = ["train.n_steps=64", "train.n_epochs=2", "train.checkpoint_every=128",
        "train.eval_every=128", "train.eval_episodes=1", "train.eval_max_steps=40"]
LSD_REASONS = {"lidar_static", "map_stagnation"}


def _tb_accumulators(run_dir: Path) -> list:
    """The run's TensorBoard event files, loaded, in file-name order."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    out = []
    for event_file in sorted((run_dir / "tb").rglob("events.out.tfevents.*")):
        acc = EventAccumulator(str(event_file))
        acc.Reload()
        out.append(acc)
    return out


def _tb_scalars(run_dir: Path) -> set[str]:
    tags: set[str] = set()
    for acc in _tb_accumulators(run_dir):
        tags |= set(acc.Tags()["scalars"])
    return tags


@pytest.fixture(scope="module")
def trained_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished 128-step ``full`` run (oracle backend), shared read-only by several tests."""
    out = tmp_path_factory.mktemp("train") / "full"
    train(out, "full", backend="oracle", timesteps=128, seed=3, n_envs=1, overrides=TINY)
    return out


@pytest.mark.parametrize("variant", ["baseline", "lsd", "full"])
def test_each_variant_writes_checkpoints_csv_and_tensorboard(tmp_path: Path, variant: str) -> None:
    out = tmp_path / variant
    result = train(out, variant, backend="oracle", timesteps=256, seed=1, n_envs=1,
                   overrides=TINY)
    assert not result.interrupted
    assert result.timesteps == 256 and result.start_timestep == 0

    run = json.loads((out / "run.json").read_text())
    assert run["variant"] == variant and run["seed"] == 1 and run["n_envs"] == 1
    assert run["config"]["reward"]["kind"] == ("pur" if variant == "full" else "dasl")
    assert run["config"]["lsd"]["enabled"] is (variant != "baseline")
    assert run["config"]["train"]["batch_size"] == 64
    assert run["config"]["train"]["learning_rate"] == pytest.approx(3e-4)
    assert run["git_revision"] != "" and run["versions"]["stable_baselines3"] != "missing"

    # Checkpoints at rollout starts every ≥128 steps, plus the final one.
    ckpts = sorted(p.name for p in (out / "checkpoints").glob("step_*.zip"))
    assert ckpts == ["step_000000128.zip", "step_000000256.zip"]
    latest = json.loads((out / "checkpoints" / "latest.json").read_text())
    assert latest["timestep"] == 256 and latest["model"] == "step_000000256.zip"
    assert latest["seed"] == 1 and "torch" in latest["versions"]
    assert PPO.load(out / "checkpoints" / "step_000000128.zip").num_timesteps == 128
    assert PPO.load(out / "model.zip").num_timesteps == 256

    # Greedy evaluations at rollout starts every ≥128 steps and at the end; the best is kept.
    evals = read_evaluations(out)
    assert [e.timestep for e in evals] == [128, 256]
    assert all(e.episodes == 1 and 0.0 < e.mean_completeness <= 1.0 for e in evals)
    assert all(0 < e.mean_steps <= 40 for e in evals)
    assert evals[0].best  # the first evaluation is the best so far by definition
    best = max(evals, key=lambda e: e.score())
    meta = json.loads((out / "best_model.json").read_text())
    assert meta["evaluation"]["timestep"] == best.timestep and meta["seed"] == 1
    assert PPO.load(out / "best_model.zip").num_timesteps == best.timestep

    header = (out / "episodes.csv").read_text().splitlines()[0]
    assert tuple(header.split(",")) == COLUMNS
    rows = read_episodes(out / "episodes.csv")
    assert rows, "256 steps with a random policy end at least one episode"
    assert [r.episode for r in rows] == list(range(1, len(rows) + 1))
    assert all(r.variant == variant and r.seed == 1 and r.env == 0 for r in rows)
    assert all(r.timestep <= 256 for r in rows)
    assert sum(r.steps for r in rows) <= 256
    assert all(r.sim_time == pytest.approx(0.2 * r.steps) for r in rows)
    assert all(0.0 <= r.coverage <= 1.0 and r.path_length >= 0.0 for r in rows)
    reasons = {r.termination_reason for r in rows}
    if variant == "baseline":
        assert reasons <= {"collision", "time_limit"}
    else:
        assert reasons <= LSD_REASONS | {"collision", "time_limit"}
    # A terminated episode's return: at most 2 per step (1 + tanh ≤ 2) and −100 at the end.
    assert all(r.reward <= 2 * (r.steps - 1) - 100 + 1e-9
               for r in rows if r.termination_reason != "time_limit")

    tags = _tb_scalars(out)
    assert {"train/value_loss", "train/policy_gradient_loss", "rollout/ep_rew_mean"} <= tags
    assert {"episode/coverage", "episode/path_length"} <= tags
    assert result.episodes == len(rows)


def test_resume_continues_from_the_saved_timestep(tmp_path: Path, trained_run: Path) -> None:
    out = tmp_path / "run"
    shutil.copytree(trained_run, out)
    before = read_episodes(out / "episodes.csv")
    result = train(out, resume=True, timesteps=256)
    assert result.start_timestep == 128 and result.timesteps == 256
    model = PPO.load(out / "model.zip")
    assert model.num_timesteps == 256
    assert model._total_timesteps == 256  # the schedule runs over the whole budget
    latest = json.loads((out / "checkpoints" / "latest.json").read_text())
    assert latest["timestep"] == 256
    after = read_episodes(out / "episodes.csv")
    assert after[: len(before)] == before
    assert [r.episode for r in after] == list(range(1, len(after) + 1))
    assert all(r.timestep > 128 for r in after[len(before):])
    run = json.loads((out / "run.json").read_text())
    assert run["config"]["train"]["total_timesteps"] == 256
    assert [r["timestep"] for r in run["resumes"]] == [128]
    # the evaluation of the checkpoint is kept, the resumed part adds its own
    assert [e.timestep for e in read_evaluations(out)] == [128, 256]
    assert "total_timesteps: 256" in (out / "config.yaml").read_text()
    # The resumed run keeps logging to the same TensorBoard run folder.
    assert [p.name for p in (out / "tb").iterdir()] == ["PPO_1"]


def test_a_run_recorded_before_train_rollout_existed_resumes_in_lockstep(
        tmp_path: Path, trained_run: Path) -> None:
    out = tmp_path / "run"
    shutil.copytree(trained_run, out)
    run = json.loads((out / "run.json").read_text())
    assert run["config"]["train"].pop("rollout") == "async"  # today's default
    (out / "run.json").write_text(json.dumps(run))
    train(out, resume=True, timesteps=256)
    resumed = json.loads((out / "run.json").read_text())
    assert resumed["config"]["train"]["rollout"] == "lockstep"
    assert "rollout: lockstep" in (out / "config.yaml").read_text()


def test_resume_drops_episode_rows_after_the_checkpoint(tmp_path: Path, trained_run: Path) -> None:
    out = tmp_path / "run"
    shutil.copytree(trained_run, out)
    before = read_episodes(out / "episodes.csv")
    with (out / "episodes.csv").open("a") as handle:  # rows a hard kill left behind
        handle.write("full,3,999,0,200,10,2.0,0.4,0.1,-99.0,collision\n")
        handle.write("full,3,1000,0,2")  # torn line
    train(out, resume=True, timesteps=192)
    after = read_episodes(out / "episodes.csv")
    assert after[: len(before)] == before
    assert all(r.episode < 999 for r in after)


def test_gtsam_backend_with_two_subprocess_envs(tmp_path: Path) -> None:
    out = tmp_path / "gtsam"
    result = train(out, "full", backend="gtsam", timesteps=128, seed=0, n_envs=2,
                   overrides=["train.n_steps=32", "train.n_epochs=1", "train.batch_size=32",
                              "train.checkpoint_every=64"])
    assert result.timesteps == 128
    assert PPO.load(out / "model.zip").num_timesteps == 128
    assert PPO.load(out / "model.zip").n_envs == 2
    assert (out / "checkpoints" / "step_000000064.zip").is_file()
    rows = read_episodes(out / "episodes.csv")
    assert {r.env for r in rows} <= {0, 1}


def test_bad_input_is_a_clear_error(tmp_path: Path, trained_run: Path) -> None:
    with pytest.raises(UnknownNameError, match="unknown variant 'fast'"):
        train(tmp_path / "a", "fast", backend="oracle")
    with pytest.raises(ConfigError, match=r"train\.gama"):
        train(tmp_path / "a", "full", backend="oracle", overrides=["train.gama=0.9"])
    with pytest.raises(ConfigError, match=r"fixes lsd\.enabled"):
        train(tmp_path / "a", "full", backend="oracle", overrides=["lsd.enabled=false"])
    for bad in (0, -5):
        with pytest.raises(InvalidArgumentError, match="--timesteps must be a positive"):
            train(tmp_path / "a", "full", backend="oracle", timesteps=bad)
    with pytest.raises(UnknownNameError, match="nowhere"):
        train(tmp_path / "a", "full", world="nowhere", backend="oracle", n_envs=2)
    with pytest.raises(UnknownNameError, match="nope"):
        train(tmp_path / "a", "full", backend="nope", n_envs=2)
    with pytest.raises(InvalidArgumentError, match="--variant is required"):
        train(tmp_path / "a", backend="oracle")
    (tmp_path / "empty").mkdir()
    with pytest.raises(CheckpointError, match="not a training run folder"):
        train(tmp_path / "empty", resume=True)
    assert list((tmp_path / "empty").iterdir()) == []
    assert not (tmp_path / "a").exists()

    out = tmp_path / "copy"
    shutil.copytree(trained_run, out)
    shutil.rmtree(out / "checkpoints")
    with pytest.raises(CheckpointError, match="holds no checkpoint"):
        train(out, resume=True, timesteps=256)


def test_resume_refuses_a_different_config_and_nothing_is_overwritten(
    tmp_path: Path, trained_run: Path
) -> None:
    out = tmp_path / "run"
    shutil.copytree(trained_run, out)
    snapshot = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    with pytest.raises(CheckpointError, match=r"train\.gamma"):
        train(out, resume=True, timesteps=256, overrides=["train.gamma=0.9"])
    with pytest.raises(CheckpointError, match="--variant 'lsd' differs"):
        train(out, "lsd", resume=True, timesteps=256)
    with pytest.raises(CheckpointError, match="--seed 4 differs"):
        train(out, resume=True, seed=4, timesteps=256)
    with pytest.raises(InvalidArgumentError, match="already at 128 of 128"):
        train(out, resume=True)
    from pulslam.errors import ResultsError

    with pytest.raises(ResultsError, match="--force"):
        train(out, "full", backend="oracle", timesteps=64, n_envs=1, overrides=TINY)
    after = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert after == snapshot


def test_force_replaces_the_previous_run(tmp_path: Path, trained_run: Path) -> None:
    out = tmp_path / "run"
    shutil.copytree(trained_run, out)
    train(out, "baseline", backend="oracle", timesteps=64, n_envs=1, overrides=TINY, force=True)
    assert json.loads((out / "run.json").read_text())["variant"] == "baseline"
    assert sorted(p.name for p in (out / "checkpoints").glob("*.zip")) == ["step_000000064.zip"]
    assert {r.variant for r in read_episodes(out / "episodes.csv")} <= {"baseline"}


def test_cli_errors_are_one_line_with_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cases = [
        (["--variant", "fast"], "unknown agent 'fast'"),
        (["--variant", "pul", "--set", "train.nope=1"], "unknown config key 'train.nope'"),
        (["--variant", "pul", "--timesteps", "0"], "--timesteps must be a positive integer"),
        (["--resume"], "not a training run folder"),
    ]
    (tmp_path / "out").mkdir()
    for args, message in cases:
        with pytest.raises(SystemExit) as exc:
            main(["train", "--out", str(tmp_path / "out"), "--backend", "oracle", *args])
        assert exc.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0]


def test_cli_trains_and_plots(tmp_path: Path) -> None:
    out = tmp_path / "cli"
    overrides = [arg for s in TINY for arg in ("--set", s)]
    main(["train", "--variant", "lsd", "--backend", "oracle", "--timesteps", "256", "--seed", "1",
          "--n-envs", "1", "--no-progress", "--out", str(out), *overrides])
    assert PPO.load(out / "model.zip").num_timesteps == 256
    rows = read_episodes(out / "episodes.csv")
    assert rows  # the same seeded run as test_each_variant_…[lsd]
    assert (out / "training.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    png = tmp_path / "ablation.png"
    main(["plot-training", str(out), str(out / "episodes.csv"), "--out", str(png)])
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(SystemExit) as exc:  # refuses to overwrite without --force
        main(["plot-training", str(out), "--out", str(png)])
    assert exc.value.code == 2


def test_ctrl_c_saves_a_checkpoint_and_exits_130(tmp_path: Path) -> None:
    out = tmp_path / "interrupted"
    cmd = [sys.executable, "-m", "pulslam.cli", "train", "--variant", "full", "--backend",
           "oracle", "--n-envs", "1", "--timesteps", "1000000", "--no-progress",
           "--set", "train.n_steps=64", "--set", "train.n_epochs=1",
           "--set", "train.checkpoint_every=64", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"))
    try:
        deadline = time.monotonic() + 900  # a guard against hanging, not a speed assertion
        while time.monotonic() < deadline and proc.poll() is None:
            if (out / "checkpoints" / "latest.json").is_file():
                break
            time.sleep(0.2)
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert b"--resume" in err
    latest = json.loads((out / "checkpoints" / "latest.json").read_text())
    assert latest["interrupted"] is True
    assert latest["timestep"] > 0  # the step it stopped at (tests/test_train_ux.py: exact)
    model = PPO.load(out / "checkpoints" / latest["model"])
    assert model.num_timesteps == latest["timestep"]


def test_evaluation_ranking_prefers_no_collision_then_completeness() -> None:
    from pulslam.training.evaluation import EvaluationRow

    def row(t: int, completeness: float, collisions: int) -> EvaluationRow:
        return EvaluationRow(t, 2, completeness, completeness, collisions, 100.0, "", False)

    rows = [row(10, 0.99, 1), row(20, 0.80, 0), row(30, 0.95, 0), row(40, 0.95, 0)]
    assert max(rows, key=EvaluationRow.score).timestep == 40  # ties keep the newer policy
    assert max(rows[:2], key=EvaluationRow.score).timestep == 20



def test_linear_learning_rate_schedule_decays_to_zero_and_survives_save(tmp_path: Path) -> None:
    from stable_baselines3.common.utils import LinearSchedule

    from pulslam.train import learning_rate

    assert learning_rate(3e-4, "constant") == 3e-4
    lin = learning_rate(3e-4, "linear")
    assert isinstance(lin, LinearSchedule)
    assert lin(1.0) == pytest.approx(3e-4) and lin(0.25) == pytest.approx(7.5e-5)
    assert lin(0.0) == 0.0 and lin(-0.1) == 0.0
    with pytest.raises(InvalidArgumentError, match="learning_rate_schedule"):
        learning_rate(3e-4, "cosine")

    out = tmp_path / "lin"
    train(out, "full", backend="oracle", timesteps=128, seed=2, n_envs=1,
          overrides=[*TINY, "train.learning_rate_schedule=linear"])
    model = PPO.load(out / "model.zip")
    # The saved schedule is the linear one, and the last update ran at its end (SB3 updates
    # after the rollout that completes the budget: progress_remaining 0).
    assert model.lr_schedule(1.0) == pytest.approx(3e-4)
    assert model.lr_schedule(0.5) == pytest.approx(1.5e-4)
    lr = model.policy.optimizer.param_groups[0]["lr"]
    assert lr == 0.0
    with pytest.raises(ConfigError, match="learning_rate_schedule"):
        train(tmp_path / "bad", "full", backend="oracle", timesteps=64, n_envs=1,
              overrides=[*TINY, "train.learning_rate_schedule=cosine"])


def test_linear_entropy_schedule_sets_ent_coef_before_each_update(tmp_path: Path) -> None:
    from pulslam.training.callbacks import scheduled_ent_coef

    assert scheduled_ent_coef(0.01, 0.0, 0, 100) == 0.01
    assert scheduled_ent_coef(0.01, 0.0, 25, 100) == pytest.approx(0.0075)
    assert scheduled_ent_coef(0.01, 0.002, 100, 100) == pytest.approx(0.002)
    assert scheduled_ent_coef(0.01, 0.002, 150, 100) == pytest.approx(0.002)  # clamped

    out = tmp_path / "ent"
    train(out, "full", backend="oracle", timesteps=100, seed=2, n_envs=1,
          overrides=[*TINY, "train.ent_coef=0.01", "train.ent_coef_schedule=linear",
                     "train.ent_coef_final=0.004"])
    # 100 steps round up to two whole 64-step rollouts (128 steps, the schedule's total): the
    # updates ran at num_timesteps 64 (0.01 − 0.006 · 64/128) and 128 (the final value).
    logged = [e.value for acc in _tb_accumulators(out) for e in acc.Scalars("train/ent_coef")]
    assert logged == pytest.approx([0.007, 0.004])
    assert PPO.load(out / "model.zip").ent_coef == pytest.approx(0.004)

    constant = tmp_path / "constant"
    train(constant, "full", backend="oracle", timesteps=64, seed=2, n_envs=1,
          overrides=[*TINY, "train.ent_coef=0.01"])
    assert PPO.load(constant / "model.zip").ent_coef == pytest.approx(0.01)
    with pytest.raises(ConfigError, match="ent_coef_schedule"):
        train(tmp_path / "bad", "full", backend="oracle", timesteps=64, n_envs=1,
              overrides=[*TINY, "train.ent_coef_schedule=cosine"])

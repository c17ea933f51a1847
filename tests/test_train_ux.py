"""Training a user can follow: real step counts, progress without a terminal, Ctrl-C at the
current step, run folders that resume from any directory (tiny PPO, oracle backend)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import pytest
import torch
from stable_baselines3 import PPO

from pulslam.errors import CheckpointError
from pulslam.train import train
from pulslam.training.progress import format_duration, planned_timesteps, progress_line

TINY = ["train.n_steps=64", "train.n_epochs=1", "train.checkpoint_every=64",
        "train.eval_every=0"]

ROOM = """
name: room
description: a 3 m x 2.5 m room with a pillar
resolution: 0.02
bounds: {xmin: 0.0, ymin: 0.0, xmax: 3.0, ymax: 2.5, wall_thickness: 0.1}
circles:
  - {center: [1.5, 1.3], radius: 0.2}
starts:
  - [0.6, 0.6, 0.0]
t_max: 100.0
"""


def test_planned_timesteps_rounds_up_to_whole_rollouts() -> None:
    assert planned_timesteps(5000, 0, 2048 * 3) == 6144
    assert planned_timesteps(6144, 0, 2048 * 3) == 6144
    assert planned_timesteps(300, 100, 64) == 356  # from a Ctrl-C checkpoint at step 100
    assert planned_timesteps(100, 100, 64) == 100


def test_progress_line_by_hand() -> None:
    line = progress_line(4096, 20480, 212.0, [0.4, 0.5, 0.33])
    # ETA = (20480 - 4096) / 212 = 77.3 s → 1m17s; mean coverage (0.4 + 0.5 + 0.33) / 3 = 0.41
    assert line == ("train: 4,096/20,480 steps (20.0 %), 212 steps/s, ETA 1m17s, "
                    "mean coverage 0.41 (3 ep.)")
    assert progress_line(0, 10, 0.0, []).endswith("ETA ?, mean coverage -")
    assert [format_duration(s) for s in (5, 75, 3725)] == ["5s", "1m15s", "1h02m"]


def test_piped_training_prints_progress_lines_and_the_real_total(tmp_path: Path) -> None:
    out = tmp_path / "piped"
    cmd = [sys.executable, "-m", "pulslam.cli", "train", "--variant", "full", "--backend",
           "oracle", "--n-envs", "1", "--timesteps", "150", "--seed", "2",
           "--progress-every", "0.05", "--out", str(out)]
    for setting in TINY:
        cmd += ["--set", setting]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600,
                          env=dict(os.environ, PYTHONUNBUFFERED="1"))
    assert proc.returncode == 0, proc.stderr
    # 150 is not a whole number of 64-step rollouts: one line says so, 192 steps are trained
    notes = [ln for ln in proc.stderr.splitlines() if ln.startswith("note: timesteps")]
    assert notes == ["note: timesteps 150 is not a whole number of rollouts (train.n_steps 64 "
                     "× n_envs 1 = 64 steps); training 192 steps"]
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("train: ")]
    assert len(lines) >= 2, proc.stdout
    counts = [int(ln.split()[1].split("/")[0].replace(",", "")) for ln in lines]
    assert counts == sorted(counts) and all("/192 steps" in ln for ln in lines)
    assert lines[-1].startswith("train: 192/192 steps (100.0 %)")
    assert PPO.load(out / "model.zip").num_timesteps == 192
    run = json.loads((out / "run.json").read_text())
    assert run["config"]["train"]["total_timesteps"] == 192


class _SigintAfter(gym.Wrapper):
    """Counts env steps; sends this process SIGINT (a Ctrl-C) on step ``STOP_AT``."""

    STOP_AT = 100
    steps = 0

    def step(self, action: Any) -> Any:
        result = self.env.step(action)
        type(self).steps += 1
        if type(self).steps == self.STOP_AT:
            os.kill(os.getpid(), signal.SIGINT)
        return result


def _sigint_env(**kwargs: Any) -> gym.Env:
    from pulslam.env import ExplorationEnv

    return _SigintAfter(ExplorationEnv(**kwargs))


def test_ctrl_c_checkpoint_is_at_the_steps_done_and_trained_on_them(tmp_path: Path) -> None:
    out = tmp_path / "stopped"
    _SigintAfter.steps = 0
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        result = train(out, "full", backend="oracle", timesteps=10_000, seed=4, n_envs=1,
                       overrides=TINY, env_factory=_sigint_env)
    finally:
        signal.signal(signal.SIGINT, previous)
    assert result.interrupted
    assert _SigintAfter.steps == 100  # no step after the Ctrl-C
    latest = json.loads((out / "checkpoints" / "latest.json").read_text())
    assert latest["timestep"] == 100 == result.timesteps  # not the rollout start (64)
    assert latest["interrupted"] is True
    # the 36 steps since the rollout start were trained on: the weights moved since step 64
    at_64 = PPO.load(out / "checkpoints" / "step_000000064.zip", device="cpu")
    at_100 = PPO.load(out / "checkpoints" / latest["model"], device="cpu")
    assert at_100.num_timesteps == 100
    assert latest["trainer_state"]["n_updates"] == 2  # two updates of one epoch each
    moved = [not torch.equal(a, b) for a, b in zip(at_64.policy.state_dict().values(),
                                                   at_100.policy.state_dict().values(),
                                                   strict=True)]
    assert any(moved)
    # the resumed run continues from step 100 in whole rollouts: 100 + 2 × 64
    resumed = train(out, resume=True, timesteps=228)
    assert resumed.start_timestep == 100 and resumed.timesteps == 228


def test_run_with_a_world_file_resumes_from_another_directory(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    first = tmp_path / "first"
    (first / "maps").mkdir(parents=True)
    (first / "maps" / "room.yaml").write_text(ROOM)
    monkeypatch.chdir(first)
    train("run", "full", world="maps/room.yaml", backend="oracle", timesteps=64, seed=1,
          n_envs=1, overrides=TINY)
    run = json.loads((first / "run" / "run.json").read_text())
    assert run["world"] == "maps/room.yaml"
    [record] = run["world_files"]
    assert record["entry"] == "maps/room.yaml" and record["file"] == "worlds/0-room.yaml"
    assert len(record["digest"]) == 64
    # move the run folder, delete the original map, resume from elsewhere
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (first / "run").rename(elsewhere / "run")
    (first / "maps" / "room.yaml").unlink()
    monkeypatch.chdir(tmp_path)
    result = train("elsewhere/run", resume=True, timesteps=128)
    assert result.start_timestep == 64 and result.timesteps == 128
    # a copy edited behind the run's back is refused, naming it
    copy = elsewhere / "run" / "worlds" / "0-room.yaml"
    copy.write_text(copy.read_text().replace("t_max: 100.0", "t_max: 50.0"))
    with pytest.raises(CheckpointError, match=r"0-room\.yaml.*other content"):
        train("elsewhere/run", resume=True, timesteps=192)


def test_an_older_run_folder_still_resumes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch
                                           ) -> None:
    """Run folders from before world copies: a named world resumes anywhere; a relative
    world file resumes from its directory and is a clear error elsewhere."""
    start = tmp_path / "start"
    start.mkdir()
    (start / "room.yaml").write_text(ROOM)
    monkeypatch.chdir(start)
    train("run", "full", world="room.yaml", backend="oracle", timesteps=64, seed=1, n_envs=1,
          overrides=TINY)
    run_json = start / "run" / "run.json"
    old = json.loads(run_json.read_text())
    del old["world_files"]
    run_json.write_text(json.dumps(old))
    monkeypatch.chdir(tmp_path)
    with pytest.raises(CheckpointError, match=r"'room\.yaml' is a path relative"):
        train("start/run", resume=True, timesteps=128)
    monkeypatch.chdir(start)
    assert train("run", resume=True, timesteps=128).timesteps == 128

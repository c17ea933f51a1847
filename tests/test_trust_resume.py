"""Trust: ``train --resume`` reads weights only, survives a truncated newest checkpoint, and
continues exactly as SB3's own loader would.

Hostile run folders are built in ``tmp_path`` from a genuine tiny run (oracle backend, 64-step
rollouts, checkpoints at 64 and 128 steps).
"""

from __future__ import annotations

import base64
import contextlib
import json
import logging
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch

from pulslam.cli import main
from pulslam.errors import CheckpointError
from pulslam.train import TrainSettings, build_model, resume_seed, train
from pulslam.training.checkpoints import restore_checkpoint, usable_checkpoint

TINY = ["train.n_steps=64", "train.n_epochs=2", "train.checkpoint_every=64",
        "train.eval_every=0"]


@pytest.fixture(scope="module")
def run128(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished 128-step ``full`` run with checkpoints at 64 and 128 steps."""
    out = tmp_path_factory.mktemp("resume") / "run"
    train(out, "full", backend="oracle", timesteps=128, seed=3, n_envs=1, overrides=TINY,
          progress_bar=False)
    return out


def _copy(run: Path, dst: Path) -> Path:
    shutil.copytree(run, dst)
    return dst


def _replace_member(path: Path, name: str, data: bytes) -> None:
    with zipfile.ZipFile(path) as zin:
        members = {i.filename: zin.read(i.filename) for i in zin.infolist()}
    members[name] = data
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zout:
        for member, content in members.items():
            zout.writestr(member, content)


def _writes_marker(marker: str) -> object:
    def schedule(progress: float) -> float:  # runs if SB3 ever calls the unpickled schedule
        with open(marker, "w") as handle:
            handle.write("pwned")
        return 3e-4

    return schedule


def _evil_data(path: Path, marker: Path) -> bytes:
    """SB3's ``data`` JSON whose pickled entries are payloads: a cloudpickled function that
    writes ``marker`` (the learning-rate schedule SB3 calls while training) and an object
    whose unpickling writes ``marker`` at once."""
    import cloudpickle

    class _OpensOnLoad:
        def __reduce__(self) -> tuple[object, tuple[str, str]]:
            return (open, (str(marker), "w"))

    with zipfile.ZipFile(path) as archive:
        data = json.loads(archive.read("data"))
    function = base64.b64encode(cloudpickle.dumps(_writes_marker(str(marker)))).decode()
    immediate = base64.b64encode(cloudpickle.dumps(_OpensOnLoad())).decode()
    for key in ("lr_schedule", "learning_rate"):
        data[key] = {":type:": "<class 'function'>", ":serialized:": function}
    data["policy_class"] = {":type:": "<class 'type'>", ":serialized:": immediate}
    return json.dumps(data).encode()


def test_resume_never_unpickles_the_checkpoint_data(run128: Path, tmp_path: Path) -> None:
    out = _copy(run128, tmp_path / "run")
    marker = tmp_path / "pwned"
    newest = out / "checkpoints" / "step_000000128.zip"
    _replace_member(newest, "data", _evil_data(newest, marker))
    result = train(out, resume=True, timesteps=192, progress_bar=False)
    assert result.start_timestep == 128 and result.timesteps == 192
    assert not marker.exists()


def test_payload_is_real_under_sb3s_loader(run128: Path, tmp_path: Path) -> None:
    """The same hostile zip does run its payload under ``PPO.load`` (so the test above can
    fail)."""
    from stable_baselines3 import PPO

    out = _copy(run128, tmp_path / "run")
    marker = tmp_path / "pwned"
    newest = out / "checkpoints" / "step_000000128.zip"
    _replace_member(newest, "data", _evil_data(newest, marker))
    with contextlib.suppress(Exception):  # what SB3 does with the payload's result is moot
        PPO.load(newest, device="cpu")
    assert marker.exists()


def test_truncated_newest_checkpoint_falls_back_to_the_previous(
    run128: Path, tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    out = _copy(run128, tmp_path / "run")
    newest = out / "checkpoints" / "step_000000128.zip"
    newest.write_bytes(newest.read_bytes()[: newest.stat().st_size // 2])
    with caplog.at_level(logging.WARNING, logger="pulslam.training.checkpoints"):
        result = train(out, resume=True, timesteps=192, progress_bar=False)
    assert result.start_timestep == 64 and result.timesteps == 192
    assert "step_000000128.zip" in caplog.text and "step_000000064.zip" in caplog.text
    run = json.loads((out / "run.json").read_text())
    assert [r["timestep"] for r in run["resumes"]] == [64]


def test_no_readable_checkpoint_is_one_line_and_run_json_is_unchanged(
    run128: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = _copy(run128, tmp_path / "run")
    for zip_path in (out / "checkpoints").glob("step_*.zip"):
        zip_path.write_bytes(zip_path.read_bytes()[:100])
    before = (out / "run.json").read_bytes()
    with pytest.raises(SystemExit) as exc:
        main(["train", "--out", str(out), "--resume", "--timesteps", "192", "--no-progress"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("pulslam: error: --resume:")
    assert "cannot be read" in err[0] or "not a valid zip" in err[0]
    assert (out / "run.json").read_bytes() == before  # no resume recorded


def test_usable_checkpoint_refuses_a_folder_without_checkpoints(tmp_path: Path) -> None:
    with pytest.raises(CheckpointError, match="holds no checkpoint"):
        usable_checkpoint(tmp_path)


def _settings(out: Path) -> TrainSettings:
    from pulslam.config import PulslamConfig

    run = json.loads((out / "run.json").read_text())
    return TrainSettings(variant=run["variant"], world=run["world"], backend=run["backend"],
                         seed=run["seed"], n_envs=run["n_envs"],
                         config=PulslamConfig.model_validate(run["config"]))


def _venv(settings: TrainSettings):  # type: ignore[no-untyped-def]
    from pulslam.training.envs import EnvSpec, make_vec_env

    return make_vec_env(EnvSpec(world=settings.world, backend=settings.backend,
                                config=settings.config), 1)


def _params(model) -> list[np.ndarray]:  # type: ignore[no-untyped-def]
    return [p.detach().numpy().copy() for p in model.policy.parameters()]


def test_weights_only_resume_continues_exactly_like_sb3s_loader(run128: Path,
                                                                tmp_path: Path) -> None:
    """From the 64-step checkpoint: the weights-only restore and ``PPO.load`` hold the same
    weights, optimiser moments and counters, and 64 more seeded steps give bit-equal weights."""
    from stable_baselines3 import PPO

    out = _copy(run128, tmp_path / "run")
    settings = _settings(out)
    path = out / "checkpoints" / "step_000000064.zip"
    meta = json.loads(path.with_suffix(".json").read_text())
    from pulslam.safezip import load_torch_member

    weights = {"policy": load_torch_member(path, "policy.pth"),
               "optimizer": load_torch_member(path, "policy.optimizer.pth")}
    ours = build_model(settings, _venv(settings), tmp_path / "a")
    restore_checkpoint(ours, weights, meta)
    # SB3's loader of the run's own algorithm class (AsyncRolloutPPO for train.rollout async)
    theirs = type(ours).load(path, env=_venv(settings), device="cpu")
    assert isinstance(theirs, PPO)
    assert ours.num_timesteps == theirs.num_timesteps == 64
    assert ours._n_updates == theirs._n_updates
    for a, b in zip(_params(ours), _params(theirs), strict=True):
        np.testing.assert_array_equal(a, b)
    so, st = ours.policy.optimizer.state_dict(), theirs.policy.optimizer.state_dict()
    assert so["param_groups"] == st["param_groups"]
    for k in so["state"]:
        for name, value in so["state"][k].items():
            assert torch.equal(value, st["state"][k][name])
    for model in (ours, theirs):
        model.set_random_seed(resume_seed(settings.seed, 64))
        model.learn(total_timesteps=64, reset_num_timesteps=False)
    assert ours.num_timesteps == theirs.num_timesteps == 128
    for a, b in zip(_params(ours), _params(theirs), strict=True):
        np.testing.assert_array_equal(a, b)

"""Trust: loading a policy, a config or a world runs no code from the file.

* The ``policy`` explorer (and so ``pulslam evaluate`` / ``explore --method policy``) reads a
  model zip **weights only**: ``policy.pth`` through ``torch.load(weights_only=True)``, never
  SB3's ``data`` entry. A zip whose ``data`` holds a payload that creates a file when
  unpickled loads fine and creates nothing; the same zip *does* run the payload under
  ``stable_baselines3.PPO.load`` (shown below, so the payload is real) — which is why only
  ``pulslam train --resume`` of one's own runs uses SB3's loader (``docs/reliability.md``).
* A ``policy.pth`` that is a pickle with a payload is refused (:class:`CheckpointError`).
* YAML is read with a safe loader: ``!!python/...`` tags are refused in configs, world files
  and ``--set`` overrides, and their payload never runs.
* Episode arrays are read with ``numpy.load(allow_pickle=False)``.
"""

from __future__ import annotations

import base64
import contextlib
import io
import json
import pickle
import zipfile
from pathlib import Path

import numpy as np
import pytest

from pulslam.errors import CheckpointError, ConfigError, WorldError


class _CreatesFile:
    """Unpickling this calls ``open(marker, "w")``: a stand-in for arbitrary code."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple[object, tuple[str, str]]:
        return (open, (str(self.marker), "w"))


def _payload(marker: Path) -> bytes:
    return pickle.dumps(_CreatesFile(marker))


@pytest.fixture(scope="module")
def policy_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A genuine SB3 model zip of the paper's network (no training) with its config.yaml."""
    import yaml
    from stable_baselines3 import PPO

    from pulslam.config import PulslamConfig
    from pulslam.env import ExplorationEnv
    from pulslam.policy_net import paper_policy_kwargs

    folder = tmp_path_factory.mktemp("trust") / "policy"
    folder.mkdir()
    model = PPO("MultiInputPolicy", ExplorationEnv("env1", backend="oracle"), n_steps=64,
                batch_size=64, policy_kwargs=paper_policy_kwargs(), seed=0, device="cpu")
    model.save(folder / "model.zip")
    (folder / "config.yaml").write_text(yaml.safe_dump(PulslamConfig().model_dump(mode="json")))
    return folder


def _rewrite_zip(src: Path, dst: Path, replace: dict[str, bytes]) -> Path:
    dst.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            zout.writestr(item, replace.get(item.filename, zin.read(item.filename)))
    (dst.parent / "config.yaml").write_bytes((src.parent / "config.yaml").read_bytes())
    return dst


def _sb3_data_with_payload(src: Path, marker: Path) -> bytes:
    """SB3's ``data`` JSON with ``policy_class`` replaced by a ``:serialized:`` payload."""
    with zipfile.ZipFile(src) as z:
        data = json.loads(z.read("data"))
    data["policy_class"] = {":type:": "<class 'type'>",
                            ":serialized:": base64.b64encode(_payload(marker)).decode()}
    return json.dumps(data).encode()


def test_policy_loader_never_unpickles_a_raw_pickle_data_entry(policy_dir: Path,
                                                               tmp_path: Path) -> None:
    from pulslam.explore.policy import load_policy

    marker = tmp_path / "pwned-raw"
    evil = _rewrite_zip(policy_dir / "model.zip", tmp_path / "raw" / "model.zip",
                        {"data": _payload(marker)})
    loaded = load_policy(evil)
    assert not marker.exists()
    genuine = load_policy(policy_dir)
    lidar = np.linspace(0.1, 1.0, 24)
    single = {"lidar": lidar, "coverage": np.array([0.3])}
    assert loaded.act(single) == genuine.act(single)  # same weights, still usable


def test_policy_loader_ignores_an_sb3_serialized_payload_that_sb3_would_run(
    policy_dir: Path, tmp_path: Path
) -> None:
    from stable_baselines3 import PPO

    from pulslam.explore.policy import load_policy

    marker = tmp_path / "pwned-sb3"
    evil = _rewrite_zip(policy_dir / "model.zip", tmp_path / "sb3" / "model.zip",
                        {"data": _sb3_data_with_payload(policy_dir / "model.zip", marker)})
    load_policy(evil)
    assert not marker.exists()
    # The payload is real: SB3's own loader runs it (the documented risk of PPO.load, used
    # only by `pulslam train --resume` on the user's own run folder).
    with contextlib.suppress(Exception):  # what SB3 does with the opened file is irrelevant
        PPO.load(evil, device="cpu")
    assert marker.exists()


def test_evaluate_input_check_loads_weights_only(policy_dir: Path, tmp_path: Path) -> None:
    """``pulslam evaluate --policy`` checks the model before running: no payload runs."""
    from pulslam.evaluate import EvalSpec, check_inputs

    marker = tmp_path / "pwned-eval"
    evil = _rewrite_zip(policy_dir / "model.zip", tmp_path / "ev" / "model.zip",
                        {"data": _sb3_data_with_payload(policy_dir / "model.zip", marker)})
    check_inputs(EvalSpec(worlds=("env1",), methods=("pul",), trials=1, backend="oracle",
                           policy_paths={"pul": str(evil)}))
    assert not marker.exists()


@pytest.mark.filterwarnings("ignore:Detected pickle protocol:UserWarning")
@pytest.mark.parametrize("form", ["raw-pickle", "torch-zip"])
def test_malicious_policy_weights_are_refused(policy_dir: Path, tmp_path: Path,
                                              form: str) -> None:
    import torch

    from pulslam.explore.policy import load_policy

    marker = tmp_path / f"pwned-{form}"
    if form == "raw-pickle":
        pth = _payload(marker)
    else:
        buffer = io.BytesIO()
        torch.save({"weights": _CreatesFile(marker)}, buffer)
        pth = buffer.getvalue()
    evil = _rewrite_zip(policy_dir / "model.zip", tmp_path / form / "model.zip",
                        {"policy.pth": pth})
    with pytest.raises(CheckpointError, match="cannot be read as weights"):
        load_policy(evil)
    assert not marker.exists()


PYTHON_TAGS = [
    "!!python/object/apply:builtins.open ['{marker}', 'w']",
    "!!python/object/new:builtins.open ['{marker}', 'w']",
    "!!python/name:os.system",
]


@pytest.mark.parametrize("tag", PYTHON_TAGS)
def test_yaml_python_tags_are_refused_everywhere(tmp_path: Path, tag: str) -> None:
    from pulslam.config import load_config
    from pulslam.sims import load_world

    marker = tmp_path / "pwned-yaml"
    value = tag.format(marker=marker)
    config = tmp_path / "c.yaml"
    config.write_text(f"lsd:\n  alpha: {value}\n")
    with pytest.raises(ConfigError, match="python/"):
        load_config(config)
    world = tmp_path / "w.yaml"
    world.write_text(f"name: {value}\nbounds: {{xmin: 0, ymin: 0, xmax: 2, ymax: 2}}\n")
    with pytest.raises(WorldError, match="python/"):
        load_world(world)
    with pytest.raises(ConfigError, match="python/"):
        load_config(overrides=[f"lsd.alpha={value}"])
    assert not marker.exists()


def test_episode_arrays_are_loaded_without_pickle(tmp_path: Path) -> None:
    from pulslam.evaluate import episode_file, load_episode_arrays

    marker = tmp_path / "pwned-npz"
    path = episode_file(tmp_path, "env1", "frontier", 0)
    path.parent.mkdir(parents=True)
    evil = np.empty(1, dtype=object)
    evil[0] = _CreatesFile(marker)
    np.savez(path, curve=evil)
    with pytest.raises(ValueError, match="allow_pickle"):
        load_episode_arrays(tmp_path, "env1", "frontier", 0)
    assert not marker.exists()

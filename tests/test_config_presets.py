"""Named presets reproduce the shipped policies' configs; provenance of every field."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from pulslam.config import PulslamConfig
from pulslam.errors import ConfigError, UnknownNameError
from pulslam.presets import load_preset, preset_config, preset_names, preset_overrides
from pulslam.provenance import EXPERIMENT_OPTIONS, config_rows, field_source
from pulslam.training.variants import variant_config
from pulslam.vocabulary import agent_name, training_variant
from pulslam.yamlio import load_yaml_file

ROOT = Path(__file__).resolve().parents[1]
POLICIES = ROOT / "pulslam" / "policies"
# Presets of the policies shipped in this tree (a preset may name a policy not shipped yet).
SHIPPED = [n for n in preset_names()
           if (POLICIES / str(load_preset(n)[0].policy) / "config.yaml").is_file()]


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-c", "from pulslam.cli import main; main()", *args],
                          env=env, cwd=cwd, capture_output=True, text=True, timeout=600)


def test_every_shipped_policy_has_a_preset() -> None:
    folders = {p.name for p in POLICIES.iterdir() if (p / "config.yaml").is_file()}
    assert {load_preset(n)[0].policy for n in SHIPPED} == folders
    assert len(SHIPPED) == len(folders)  # one preset per policy


@pytest.mark.parametrize("name", SHIPPED)
def test_preset_reproduces_the_shipped_config_exactly(name: str) -> None:
    preset, _ = load_preset(name)
    trained = PulslamConfig.model_validate(load_yaml_file(POLICIES / preset.policy /
                                                          "config.yaml"))
    variant, _ = training_variant(preset.variant)
    # What `pulslam train --preset NAME` hands to train(): the variant + the preset's overrides.
    assert variant_config(variant, None, preset_overrides(preset)) == trained
    assert preset_config(name) == trained
    run = load_yaml_file(POLICIES / preset.policy / "run.json")
    assert run["variant"] == variant
    assert {k: run[k] for k in ("world", "seed", "backend")} == {
        k: preset.run[k] for k in ("world", "seed", "backend")}


def test_paper_preset_is_table_1_literally() -> None:
    cfg = preset_config("paper")
    assert (cfg.lsd.alpha, cfg.lsd.omega, cfg.lsd.window, cfg.lsd.window_unit, cfg.lsd.beta) == (
        0.98, 10, 20.0, "seconds", 0.05)
    assert (cfg.reward.kind, cfg.lsd.enabled, cfg.env.n_beams, cfg.reward.eta) == (
        "pur", True, 24, 1.0)
    t = cfg.train
    assert (t.batch_size, t.total_timesteps, t.gamma, t.learning_rate) == (64, 350_000, 0.99,
                                                                           3e-4)
    assert cfg.env.max_episode_steps == 5000


def test_old_names_are_aliases_that_say_what_they_became() -> None:
    preset, note = load_preset("full")
    assert preset.name == "pul-env1" and note == "preset 'full' is now called 'pul-env1'"
    assert load_preset("baseline")[0].name == "dasl-env1"
    assert agent_name("pur") == ("pul", "'pur' is now called 'pul' (PUL-SLAM: PUR reward "
                                 "(eq. 1-2) + LSD, the paper's method)")
    assert training_variant("dasl-lsd") == ("lsd", None)
    with pytest.raises(UnknownNameError, match="agents: pul, dasl, dasl-lsd"):
        agent_name("ours")
    with pytest.raises(UnknownNameError, match="presets: dasl, dasl-env1, dasl-lsd, paper, pul"):
        load_preset("nope")


def test_a_bad_preset_file_names_file_and_field(tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    import pulslam.presets as presets

    (tmp_path / "mine.yaml").write_text("description: x\nvariant: fancy\nconfig: {}\n")
    monkeypatch.setattr(presets, "PRESETS_DIR", tmp_path)
    with pytest.raises(ConfigError, match=r"mine.yaml: field 'variant' = 'fancy'; valid: pul"):
        load_preset("mine")
    (tmp_path / "mine.yaml").write_text("variant: pul\nconfig: {lsd: {alpha: 2}}\n")
    with pytest.raises(ConfigError, match=r"lsd\.alpha"):
        preset_config("mine")


def test_adding_a_preset_is_dropping_a_yaml_file(tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    import pulslam.presets as presets

    (tmp_path / "pul-paper.yaml").write_text(
        "description: literal\nvariant: pul\nconfig: {lsd: {alpha: 0.98}}\n"
        "run: {world: env2, seed: 4}\n")
    monkeypatch.setattr(presets, "PRESETS_DIR", tmp_path)
    assert preset_names() == ["pul-paper"]
    assert preset_config("pul-paper").lsd.alpha == 0.98
    assert load_preset("pul-paper")[0].run == {"world": "env2", "seed": 4}


# --------------------------------------------------------------------------- provenance
TABLE1 = {
    "train.batch_size": 64, "env.max_episode_steps": 5000, "train.total_timesteps": 350_000,
    "train.gamma": 0.99, "train.learning_rate": 3e-4, "reward.eta": 1.0, "env.n_beams": 24,
    "lsd.alpha": 0.98, "lsd.omega": 10, "lsd.window": 20.0, "lsd.beta": 0.05,
}


def test_table_1_fields_are_exactly_those_sourced_to_table_1() -> None:
    rows = config_rows(PulslamConfig())
    assert {r.key: r.default for r in rows if r.source == "paper Table 1"} == TABLE1
    assert len(rows) == len({r.key for r in rows})


def test_agent_sections_give_an_explicit_source_for_every_field() -> None:
    from pulslam import config

    for model in (config.RewardConfig, config.LSDConfig, config.EnvConfig,
                  config.MetricsConfig, config.TrainConfig):
        for name, info in model.model_fields.items():
            assert isinstance(info.json_schema_extra, dict), f"{model.__name__}.{name}"
            assert field_source(model, name) == info.json_schema_extra["source"]


def test_experiment_options_are_used_by_no_shipped_policy_or_preset() -> None:
    configs = [PulslamConfig.model_validate(load_yaml_file(p))
               for p in sorted(POLICIES.glob("*/config.yaml"))]
    configs += [preset_config(name) for name in preset_names()]
    rows = {r.key: r for r in config_rows(PulslamConfig())}
    assert set(EXPERIMENT_OPTIONS) <= set(rows)
    for cfg in configs:
        changed = {r.key for r in config_rows(cfg) if r.value != r.default}
        assert not changed & set(EXPERIMENT_OPTIONS)
    assert rows["lsd.rate"].source.endswith("[experiment option]")


def test_rows_name_the_layer_that_set_each_value() -> None:
    cfg = preset_config("pul-env1", overrides=("lsd.beta=0.1",))
    layers = [("variant", {"lsd.alpha", "reward.kind"}), ("preset", {"lsd.window_unit"}),
              ("--set", {"lsd.beta"})]
    rows = {r.key: r for r in config_rows(cfg, layers)}
    assert (rows["lsd.alpha"].value, rows["lsd.alpha"].set_by) == (0.9995, "variant")
    assert (rows["lsd.window_unit"].value, rows["lsd.window_unit"].set_by) == ("steps",
                                                                               "preset")
    assert (rows["lsd.beta"].value, rows["lsd.beta"].set_by) == (0.1, "--set")
    assert (rows["lsd.omega"].set_by, rows["lsd.omega"].default) == ("default", 10)


# ------------------------------------------------------------------------------- the CLI
def test_config_show_preset_changed(tmp_path: Path) -> None:
    done = _cli("config", "show", "--preset", "full", "--changed", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stderr.strip() == "note: preset 'full' is now called 'pul-env1'"
    lines = [line.split() for line in done.stdout.splitlines()]
    assert [line[0] for line in lines] == ["lsd.alpha", "lsd.window_unit", "lsd.increment_floor",
                                           "train.rollout", "train.ent_coef", "train.eval_every",
                                           "train.eval_episodes"]
    assert lines[0][:5] == ["lsd.alpha", "0.9995", "variant", "pul", "paper"]
    assert lines[1][:4] == ["lsd.window_unit", "steps", "preset", "pul-env1"]


def test_config_show_yaml_round_trips(tmp_path: Path) -> None:
    done = _cli("config", "show", "--preset", "dasl", "--yaml", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    (tmp_path / "c.yaml").write_text(done.stdout)
    from pulslam.config import load_config

    assert load_config(tmp_path / "c.yaml") == preset_config("dasl")


def test_train_preset_refuses_config_and_a_contradicting_variant(tmp_path: Path) -> None:
    (tmp_path / "c.yaml").write_text("lsd: {beta: 0.1}\n")
    done = _cli("train", "--preset", "pul", "--config", str(tmp_path / "c.yaml"), "--out",
                str(tmp_path / "r"), cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.startswith("pulslam: error: --preset and --config exclude each other")
    done = _cli("train", "--preset", "pul", "--variant", "dasl", "--out", str(tmp_path / "r"),
                cwd=tmp_path)
    assert done.returncode == 2 and "contradicts --preset 'pul'" in done.stderr
    assert not (tmp_path / "r").exists()


def _weights(run: Path) -> bytes:
    with zipfile.ZipFile(run / "model.zip") as zf:
        return zf.read("policy.pth")


@pytest.mark.slow
def test_train_preset_is_bit_identical_to_the_old_flags(tmp_path: Path) -> None:
    tiny = ["--timesteps", "64", "--n-envs", "1", "--backend", "odometry", "--set",
            "train.n_steps=32", "--set", "train.batch_size=16", "--set", "train.eval_every=0",
            "--no-progress"]
    a = _cli("train", "--preset", "pul-env1", *tiny, "--out", str(tmp_path / "a"), cwd=tmp_path)
    assert a.returncode == 0, a.stderr
    old = ["--set", "lsd.window_unit=steps", "--set", "lsd.increment_floor=0.05", "--set",
           "train.ent_coef=0.01", "--set", "train.eval_every=8192", "--set",
           "train.eval_episodes=6", "--set", "train.rollout=lockstep"]  # as it was trained
    b = _cli("train", "--variant", "full", "--world", "env1", "--seed", "1", *old, *tiny,
             "--out", str(tmp_path / "b"), cwd=tmp_path)
    assert b.returncode == 0, b.stderr
    assert (tmp_path / "a" / "config.yaml").read_text() == (tmp_path / "b" /
                                                             "config.yaml").read_text()
    assert _weights(tmp_path / "a") == _weights(tmp_path / "b")

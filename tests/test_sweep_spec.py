"""Sweep specs: grid expansion, cell names and settings, digests, refused specs; the band."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pulslam.cli import main
from pulslam.errors import ConfigError
from pulslam.plots.training import mean_band
from pulslam.sweep.spec import cell_name, format_value, load_spec, parse_spec
from pulslam.yamlio import load_yaml_text

GRID = """
name: grid
fixed:
  world: env1
  timesteps: 128
  set: {train.n_steps: 64, lsd.alpha: 0.999}
axes:
  variant: [baseline, full]
  seed: [0, 1]
  set:
    reward.eta: [0.5, 1.0e-05]
"""


def _spec(tmp_path: Path, text: str, name: str = "spec.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_grid_expands_in_axis_order_with_merged_settings(tmp_path: Path) -> None:
    cells = load_spec(_spec(tmp_path, GRID)).cells()
    assert len(cells) == 8
    assert [c.name for c in cells[:3]] == [
        "variant-baseline__seed-0__reward.eta-0.5",
        "variant-baseline__seed-0__reward.eta-1.0e-05",
        "variant-baseline__seed-1__reward.eta-0.5",
    ]
    last = cells[-1]
    assert last.axes == {"variant": "full", "seed": 1, "set.reward.eta": 1e-05}
    s = last.settings
    assert (s.variant, s.seed, s.world, s.timesteps, s.preset, s.n_envs) == (
        "full", 1, "env1", 128, None, None)
    # fixed overrides first, then the axis overrides, in the text --set takes
    assert s.overrides == ("train.n_steps=64", "lsd.alpha=0.999", "reward.eta=1.0e-05")


@pytest.mark.parametrize("value", [1e-05, 0.1, -2.5e10, 3, True, False, None, "abc", "1.0",
                                   "true", [64, 64], ["a", 1.5], float("inf")])
def test_override_text_reads_back_as_the_same_value(value: object) -> None:
    assert load_yaml_text(format_value(value)) == value


def test_cell_names_are_folder_safe() -> None:
    assert cell_name({"world": "generated:rooms/3", "seed": 2}) == "world-generated_rooms_3__seed-2"
    assert cell_name({}) == "run"


def test_colliding_cell_names_are_refused() -> None:
    with pytest.raises(ConfigError, match="same folder name"):
        parse_spec({"fixed": {"variant": "full"}, "axes": {"world": ["a/b", "a:b"]}})


def test_digest_ignores_layout_and_follows_values_and_config_files(tmp_path: Path) -> None:
    base = load_spec(_spec(tmp_path, GRID)).digest
    reformatted = "# a comment\n" + GRID.replace("[baseline, full]", "\n    - baseline\n    - full")
    assert load_spec(_spec(tmp_path, reformatted, "b.yaml")).digest == base
    assert load_spec(_spec(tmp_path, GRID.replace("128", "256"), "c.yaml")).digest != base

    config = tmp_path / "extra.yaml"
    config.write_text("lsd: {omega: 12}\n")
    with_config = GRID.replace("timesteps: 128", "timesteps: 128\n  config: extra.yaml")
    first = load_spec(_spec(tmp_path, with_config, "d.yaml"))
    assert first.cells()[0].settings.config == str(config.resolve())  # relative to the spec
    config.write_text("lsd: {omega: 13}\n")
    assert load_spec(_spec(tmp_path, with_config, "d.yaml")).digest != first.digest


BAD_SPECS = {
    "unknown top key": ("axis: {seed: [0]}", "unknown key 'axis'"),
    "unknown axis key": ("fixed: {variant: full}\naxes: {sead: [0]}", "unknown key 'sead'"),
    "unknown fixed key": ("fixed: {variant: full, steps: 3}\naxes: {seed: [0]}",
                          "unknown key 'steps'"),
    "unknown config key": ("fixed: {variant: full, set: {reward.nope: 1}}\naxes: {seed: [0]}",
                           "unknown config key 'reward.nope'"),
    "empty axis": ("fixed: {variant: full}\naxes: {seed: []}", "axes.seed: empty axis"),
    "no axes": ("fixed: {variant: full}", "give at least one axis"),
    "seed of wrong type": ("fixed: {variant: full}\naxes: {seed: [0, one]}",
                           "axes.seed[1]: expected an integer >= 0, got str 'one'"),
    "bool seed": ("fixed: {variant: full}\naxes: {seed: [true]}", "got bool True"),
    "float timesteps": ("fixed: {variant: full, timesteps: 1.5}\naxes: {seed: [0]}",
                        "fixed.timesteps: expected an integer >= 1, got float 1.5"),
    "axis not a list": ("fixed: {variant: full}\naxes: {seed: 3}", "expected a list of values"),
    "override value of wrong type": (
        "fixed: {variant: full}\naxes: {seed: [0], set: {train.n_steps: [abc]}}",
        "train.n_steps"),
    "unknown variant": ("axes: {variant: [full, fll]}", "unknown variant 'fll'"),
    "fixed and axis": ("fixed: {variant: full, seed: 0}\naxes: {seed: [1]}",
                       "'seed' is both fixed and an axis"),
    "no variant": ("axes: {seed: [0]}", "a variant or a preset"),
    "variant and preset": ("fixed: {variant: full, preset: x}\naxes: {seed: [0]}",
                           "a variant or a preset"),
    "duplicate value": ("fixed: {variant: full}\naxes: {seed: [1, 1]}", "appears twice"),
    "missing config file": ("fixed: {variant: full, config: nope.yaml}\naxes: {seed: [0]}",
                            "nope.yaml' not found"),
}


@pytest.mark.parametrize("case", sorted(BAD_SPECS))
def test_bad_spec_is_one_line_error_exit_2_and_nothing_started(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], case: str
) -> None:
    text, message = BAD_SPECS[case]
    spec = _spec(tmp_path, text)
    out = tmp_path / "sweep"
    with pytest.raises(SystemExit) as exc:
        main(["sweep", str(spec), "--out", str(out)])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("pulslam: error: ") and err.count("\n") == 1, err
    assert message in err and str(spec) in err
    assert not out.exists()


def test_unknown_executor_is_refused_before_anything_is_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = _spec(tmp_path, "fixed: {variant: full}\naxes: {seed: [0]}")
    with pytest.raises(SystemExit) as exc:
        main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--executor", "slurm"])
    assert exc.value.code == 2
    assert "executor 'slurm': use one of local, ray" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


# -------------------------------------------------------------------------------- band
def test_minmax_band_is_the_lowest_and_highest_run() -> None:
    runs = np.array([[0.0, 1.0, 2.0], [2.0, 1.0, 0.0], [1.0, 4.0, 1.0]])
    mean, low, high = mean_band(runs, "minmax")
    np.testing.assert_array_equal(mean, [1.0, 2.0, 1.0])
    np.testing.assert_array_equal(low, [0.0, 1.0, 0.0])
    np.testing.assert_array_equal(high, [2.0, 4.0, 2.0])


def test_bootstrap_band_by_hand() -> None:
    # Two runs 0 and 1: a resample's mean is 0, 0.5 or 1 with probabilities 1/4, 1/2, 1/4, so
    # the 2.5th and 97.5th percentiles of 2000 resampled means are 0 and 1.
    mean, low, high = mean_band(np.array([[0.0], [1.0]]), "bootstrap")
    assert (mean[0], low[0], high[0]) == (0.5, 0.0, 1.0)
    # identical runs: no spread; one run: the band is the run
    same = mean_band(np.ones((3, 4)), "bootstrap")
    for part in same:
        np.testing.assert_array_equal(part, np.ones(4))
    one = np.array([[0.2, 0.7]])
    for part in mean_band(one, "bootstrap"):
        np.testing.assert_array_equal(part, one[0])
    # the interval of the mean lies within the runs' range, and is seeded (reproducible)
    rng = np.random.default_rng(5)
    runs = rng.normal(size=(3, 50))
    _, low, high = mean_band(runs)
    # (a resample of one run three times averages to it up to rounding)
    assert np.all(low >= runs.min(axis=0) - 1e-12) and np.all(high <= runs.max(axis=0) + 1e-12)
    assert np.all(high > low)
    np.testing.assert_array_equal(mean_band(runs)[1], low)


# ------------------------------------------------------------------ shipped spec, --fixed
def test_shipped_ablation_spec_is_three_variants_by_three_seeds() -> None:
    spec = load_spec("ablation")  # found by name among the shipped specs
    cells = spec.cells()
    assert [(c.settings.variant, c.settings.seed) for c in cells] == [
        (v, s) for v in ("baseline", "lsd", "full") for s in (0, 1, 2)]
    assert {c.settings.world for c in cells} == {"generated:all"}
    assert cells[0].name == "variant-baseline__seed-0"


def test_fixed_items_set_settings_replace_axes_and_change_the_digest(tmp_path: Path) -> None:
    path = _spec(tmp_path, GRID)
    plain = load_spec(path)
    quick = load_spec(path, ["timesteps=64", "seed=3", "set.train.n_epochs=2",
                             "set.reward.eta=0.25"])
    assert quick.digest != plain.digest
    assert quick.axis_names == ["variant"]  # seed and reward.eta are no longer axes
    s = quick.cells()[0].settings
    assert (s.timesteps, s.seed) == (64, 3)
    assert s.overrides == ("train.n_steps=64", "lsd.alpha=0.999", "train.n_epochs=2",
                           "reward.eta=0.25")
    with pytest.raises(ConfigError, match="expected key=value"):
        load_spec(path, ["timesteps"])
    with pytest.raises(ConfigError, match=r"spec file not found .*ablation"):
        load_spec(tmp_path / "missing.yaml")

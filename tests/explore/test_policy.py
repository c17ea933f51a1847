"""The ``policy`` explorer: weights-only loading, env-identical observations, determinism."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from stable_baselines3 import PPO

from pulslam.config import load_config
from pulslam.env import ExplorationEnv
from pulslam.errors import CheckpointError
from pulslam.explore.base import make_explorer
from pulslam.explore.policy import PolicyExplorer, load_policy, resolve_model
from pulslam.explore.runner import run_episode
from pulslam.run import ExplorationRun
from pulslam.train import train


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("policy") / "run"
    train(out, "full", backend="oracle", timesteps=128, seed=5, n_envs=1,
          overrides=["train.n_steps=64", "train.n_epochs=2", "train.eval_every=0"])
    return out


def test_weights_only_load_matches_sb3_load(run_dir: Path) -> None:
    loaded = load_policy(run_dir)
    assert loaded.source == run_dir / "model.zip"
    model = PPO.load(run_dir / "model.zip", device="cpu")
    rng = np.random.default_rng(0)
    for _ in range(20):
        lidar = rng.uniform(0, 1, 24).astype(np.float32)
        cov = float(rng.uniform(0, 1))
        obs = {"lidar": lidar[None], "coverage": np.array([[cov]], np.float32)}
        expected, _ = model.predict(obs, deterministic=True)
        single = {"lidar": lidar, "coverage": np.array([cov], np.float32)}
        assert loaded.act(single) == int(expected[0])
        assert loaded.act(single) == loaded.act(single)  # same obs → same action
    for name, tensor in model.policy.state_dict().items():
        assert np.array_equal(tensor.numpy(), loaded.policy.state_dict()[name].numpy()), name


def test_observation_equals_the_envs(run_dir: Path) -> None:
    loaded = load_policy(run_dir)
    env = ExplorationEnv("env1", backend="oracle", config=loaded.config, lsd=False)
    obs, _ = env.reset(seed=11)
    explorer = PolicyExplorer(loaded)
    explorer.reset(env.run)
    for _ in range(25):
        v, omega = explorer.command(env.run)
        for key, value in obs.items():
            np.testing.assert_array_equal(explorer._observation[key], value)
        assert float(obs["coverage"][0]) == pytest.approx(env.run.last.coverage)
        action = explorer.actions[-1]
        assert (v, omega) == explorer.commands[action]
        assert action == loaded.act(obs)
        obs, _, terminated, _, _ = env.step(action)
        if terminated:
            break


def test_seeded_rollouts_are_equal(run_dir: Path) -> None:
    def rollout() -> tuple[list[int], dict[str, float]]:
        run = ExplorationRun("env1", "oracle", load_config(), seed=7)
        run.reset(seed=7)
        explorer = make_explorer("policy", model=run_dir)
        result = run_episode(run, explorer, max_time=20.0)
        return list(explorer.actions), result.to_dict()

    actions_a, summary_a = rollout()
    actions_b, summary_b = rollout()
    assert len(actions_a) > 0
    assert actions_a == actions_b
    for key in ("time_s", "path_m", "completeness", "coverage", "steps"):
        if key in summary_a:
            assert summary_a[key] == summary_b[key]
    assert summary_a["termination_reason"] == summary_b["termination_reason"]


def test_sampled_actions_are_reproducible_per_seed(run_dir: Path) -> None:
    def rollout(seed: int) -> list[int]:
        run = ExplorationRun("env1", "oracle", load_config(), seed=4)
        run.reset(seed=4)
        explorer = make_explorer("policy", model=run_dir, sample=True, seed=seed)
        run_episode(run, explorer, max_time=10.0)
        return list(explorer.actions)

    a, b, c = rollout(1), rollout(1), rollout(2)
    assert a == b
    assert a != c  # a 128-step policy is close to uniform: 3^50 sequences
    loaded = load_policy(run_dir)
    single = {"lidar": np.full(24, 0.5), "coverage": np.array([0.3])}
    probs = loaded.probabilities(single)
    assert probs.shape == (3,) and probs.sum() == pytest.approx(1.0)
    assert int(np.argmax(probs)) == loaded.act(single)


def _policy_with_lsd(folder: Path, run_dir: Path, **lsd: object) -> Path:
    """``run_dir``'s model in ``folder`` with its config's ``lsd`` section updated."""
    folder.mkdir(exist_ok=True)
    shutil.copy(run_dir / "model.zip", folder / "model.zip")
    cfg = yaml.safe_load((run_dir / "config.yaml").read_text())
    cfg["lsd"].update(lsd)
    (folder / "config.yaml").write_text(yaml.safe_dump(cfg))
    return folder


def _env1_run() -> ExplorationRun:
    run = ExplorationRun("env1", "oracle", load_config(), seed=2)
    run.reset(seed=2)
    return run


def test_map_stagnation_ends_the_episode(tmp_path: Path, run_dir: Path) -> None:
    # ε = β·A_env/T_max so large that every step is stagnant; T = 2 steps of 0.2 s.
    folder = _policy_with_lsd(tmp_path / "policy", run_dir, beta=1e6, window=0.4)
    run = _env1_run()
    result = run_episode(run, make_explorer("policy", model=folder), max_time=100.0)
    assert result.termination_reason == "map_stagnation"
    assert run.steps == 2  # stagnant after step 1 (0.2 s) and step 2 (0.4 s = T) → stop


def test_the_lsd_increment_floor_of_the_policy_config_reaches_lsd(
    tmp_path: Path, run_dir: Path
) -> None:
    for floor, steps in ((0.0, None), (1000.0, 2)):  # a floor above every step's Δc_t
        folder = _policy_with_lsd(tmp_path / "policy", run_dir, window=0.4,
                                  increment_floor=floor)
        run = _env1_run()
        result = run_episode(run, make_explorer("policy", model=folder), max_time=4.0)
        if steps is None:  # the map grows every step of the first 4 s: no stagnation
            assert result.termination_reason != "map_stagnation" and run.steps == 20
        else:
            assert result.termination_reason == "map_stagnation" and run.steps == steps


def test_lidar_static_compares_the_full_scan_when_trained_so(
    tmp_path: Path, run_dir: Path
) -> None:
    folder = _policy_with_lsd(tmp_path / "policy", run_dir, scan="full")
    scans: list[np.ndarray] = []
    explorer = PolicyExplorer(load_policy(folder), stop_on=("lidar_static",))
    run_episode(_env1_run(), explorer, max_time=1.0,
                on_step=lambda r, rep: scans.append(np.asarray(rep.scan.ranges)))
    # the 1.0 s time cap ends the episode after step 5, so the detector last compared the
    # scans of steps 3 and 4, all 360 beams
    a, b = (np.minimum(s / 3.5, 1.0) for s in scans[-3:-1])
    expected = float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)))
    assert explorer.agent is not None
    assert explorer.agent.lsd.lidar.similarity == pytest.approx(expected, abs=1e-12)
    assert explorer.agent.lsd.lidar._previous.shape == (360,)


def test_explorer_builds_the_free_coverage_ratio_like_the_env(run_dir: Path) -> None:
    from pulslam.observation import coverage_observation

    loaded = load_policy(run_dir)
    cfg = loaded.config.model_copy(deep=True)
    cfg.env.coverage_ratio = "free"
    policy = type(loaded)(policy=loaded.policy, config=cfg, source=loaded.source)
    env = ExplorationEnv("env1", backend="oracle", config=cfg, lsd=False)
    obs, _ = env.reset(seed=11)
    explorer = PolicyExplorer(policy)
    explorer.reset(env.run)
    for _ in range(10):
        explorer.command(env.run)
        action = explorer.actions[-1]
        assert action == policy.act(obs)
        assert float(obs["coverage"][0]) < env.run.last.coverage  # walls are not free
        assert np.float32(coverage_observation(env.run, "free")) == obs["coverage"][0]
        obs, *_ = env.step(action)


def test_paths_inside_the_shipped_policies_resolve_from_anywhere() -> None:
    from pulslam.explore.policy import POLICIES_DIR

    assert resolve_model("full/final_model.zip") == POLICIES_DIR / "full" / "final_model.zip"
    assert resolve_model("full-literal/best_model.zip") == (
        POLICIES_DIR / "full-literal" / "best_model.zip")
    assert resolve_model("full") == POLICIES_DIR / "full" / "model.zip"


def test_missing_or_foreign_models_are_clear_errors(tmp_path: Path, run_dir: Path) -> None:
    with pytest.raises(CheckpointError, match="not found"):
        resolve_model(tmp_path / "nope.zip")
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "model.zip").write_bytes(b"not a zip")
    shutil.copy(run_dir / "config.yaml", tmp_path / "bad" / "config.yaml")
    with pytest.raises(CheckpointError, match="not a valid zip file"):
        load_policy(tmp_path / "bad")
    (tmp_path / "noconf").mkdir()
    shutil.copy(run_dir / "model.zip", tmp_path / "noconf" / "model.zip")
    with pytest.raises(CheckpointError, match=r"config\.yaml"):
        load_policy(tmp_path / "noconf" / "model.zip")
    (tmp_path / "other").mkdir()
    shutil.copy(run_dir / "model.zip", tmp_path / "other" / "model.zip")
    cfg = yaml.safe_load((run_dir / "config.yaml").read_text())
    cfg["env"]["n_beams"] = 12
    (tmp_path / "other" / "config.yaml").write_text(yaml.safe_dump(cfg))
    with pytest.raises(CheckpointError, match="do not fit"):
        load_policy(tmp_path / "other")


def test_the_shipped_pul_policy_is_the_default() -> None:
    from pulslam.explore.policy import POLICIES_DIR

    assert load_policy().source == POLICIES_DIR / "pul" / "model.zip"
    cfg = load_policy().config
    assert (cfg.env.observation, cfg.env.actions, cfg.lsd.reference) == (
        "frontier", "extended", "frontier")


def test_the_shipped_env1_policy_keeps_its_training_readings() -> None:
    from pulslam.explore.policy import POLICIES_DIR

    folder = POLICIES_DIR / "full"
    loaded = load_policy("full")
    assert loaded.source == folder / "model.zip"
    assert loaded.config.reward.kind == "pur" and loaded.config.lsd.enabled
    assert loaded.config.env.n_beams == 24 and loaded.config.train.hidden == [64, 64]
    # the readings it was trained with (README): T = 20 control steps, a 0.05 m² noise
    # floor on LSD's map increment, entropy bonus 0.01; the reward's Δc_t stays literal
    lsd = loaded.config.lsd
    assert (lsd.window, lsd.window_unit, lsd.increment_floor) == (20.0, "steps", 0.05)
    assert loaded.config.reward.increment_floor == 0.0
    assert loaded.config.train.ent_coef == pytest.approx(0.01)
    readme = (folder / "README.md").read_text()
    assert "pulslam train --world env1 --variant full" in readme
    assert (folder / "episodes.csv").is_file() and (folder / "training.png").is_file()
    rng = np.random.default_rng(1)
    single = {"lidar": rng.uniform(0, 1, 24), "coverage": np.array([0.5])}
    assert loaded.act(single) in (0, 1, 2)
    assert loaded.act(single) == load_policy("full").act(single)


@pytest.mark.parametrize(("seed", "reason", "steps"), [(1, "map_stagnation", 792),
                                                       (5, "collision", 399)])
def test_the_shipped_entropy_policy_reproduces_its_documented_env1_episodes(
    seed: int, reason: str, steps: int
) -> None:
    """Two of the ten greedy gtsam episodes in ``policies/full-ent/README.md``, exactly."""
    loaded = load_policy("full-ent")
    assert loaded.config.train.ent_coef == pytest.approx(0.01)
    run = ExplorationRun("env1", "gtsam", load_config(), seed=seed)
    run.reset(seed=seed)
    result = run_episode(run, PolicyExplorer(loaded, seed=seed), max_time=1000.0).to_dict()
    assert result["termination_reason"] == reason
    assert result["steps"] == steps
    assert result["completeness"] > 0.995


@pytest.mark.parametrize(("seed", "steps", "completeness"), [(0, 343, 0.99902), (6, 343, 0.99207)])
def test_the_shipped_full_policy_reproduces_its_documented_env1_episodes(
    seed: int, steps: int, completeness: float
) -> None:
    """Two of the ten greedy gtsam episodes in ``policies/full/README.md``, exactly."""
    run = ExplorationRun("env1", "gtsam", load_config(), seed=seed)
    run.reset(seed=seed)
    result = run_episode(run, PolicyExplorer(load_policy("full")), max_time=1000.0).to_dict()
    assert result["termination_reason"] == "map_stagnation"
    assert result["steps"] == steps
    assert result["completeness"] == pytest.approx(completeness, abs=5e-5)

"""One agent path: a policy scores the same through the gymnasium env and through
``pulslam explore --method …`` (the policy explorer), step by step."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pulslam.cli import main
from pulslam.config import load_config
from pulslam.env import ExplorationEnv
from pulslam.explore.policy import PolicyExplorer, load_policy
from pulslam.explore.runner import run_episode
from pulslam.run import ExplorationRun

MAX_TIME = 40.0  # simulated seconds of each compared episode (200 steps)


def _env_episode(policy_name: str, world: str, seed: int) -> dict[str, object]:
    loaded = load_policy(policy_name)
    cfg = loaded.config.model_copy(deep=True)
    cfg.env.start = "world"  # training-time start randomisation is not the policy's behaviour
    env = ExplorationEnv(world, backend="gtsam", config=cfg, seed=seed)
    obs, _ = env.reset(seed=seed)
    poses, actions, reason = [env.run.true_pose.copy()], [], None
    while env.run.time < MAX_TIME - 1e-9:
        action = loaded.act(obs)
        actions.append(action)
        obs, _, terminated, _, info = env.step(action)
        poses.append(info["true_pose"])
        if terminated:
            reason = info["termination_reason"]
            break
    return {"poses": np.array(poses), "actions": actions, "reason": reason or "timeout",
            "completeness": env.run.completeness(), "steps": env.run.steps}


def _explorer_episode(policy_name: str, world: str, seed: int) -> dict[str, object]:
    run = ExplorationRun(world, "gtsam", load_config(), seed=seed)
    run.reset(seed=seed)
    explorer = PolicyExplorer(load_policy(policy_name))
    result = run_episode(run, explorer, max_time=MAX_TIME)
    return {"poses": run.true_path, "actions": explorer.actions,
            "reason": result.termination_reason, "completeness": run.completeness(),
            "steps": run.steps}


@pytest.mark.parametrize("policy_name", ["pul", "full"])
@pytest.mark.parametrize(("world", "seed"), [("env2", 0), ("env3", 1)])
def test_env_loop_and_policy_explorer_agree_step_by_step(
    policy_name: str, world: str, seed: int
) -> None:
    cfg = load_policy(policy_name).config
    # the explorer's run uses the default sim/SLAM settings; the policy was trained with them
    assert cfg.sim == load_config().sim and cfg.slam == load_config().slam
    a = _env_episode(policy_name, world, seed)
    b = _explorer_episode(policy_name, world, seed)
    assert a["steps"] == b["steps"] and a["steps"] > 0
    assert a["actions"][: a["steps"]] == b["actions"][: b["steps"]]
    np.testing.assert_array_equal(a["poses"], b["poses"])
    assert a["reason"] == b["reason"]
    assert a["completeness"] == b["completeness"]


def test_the_explore_command_gives_the_same_episode(tmp_path: Path) -> None:
    main(["explore", "--world", "env2", "--method", "pul", "--seed", "0",
          "--max-time", str(MAX_TIME), "--out", str(tmp_path / "e")])
    metrics = json.loads((tmp_path / "e" / "metrics.json").read_text())
    b = _env_episode("pul", "env2", 0)
    assert metrics["steps"] == b["steps"]
    assert metrics["termination_reason"] == b["reason"]
    assert metrics["completeness"] == pytest.approx(b["completeness"], abs=1e-12)

"""``import pulslam`` registers the gymnasium id and stays light (no simulator, SLAM or torch).

Cost in seconds is measured by ``benchmarks/bench_import.py``; these tests check what the
import loads, which is what makes it cheap.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("scipy", "numba", "torch", "gtsam", "stable_baselines3", "matplotlib", "kiss_icp")


def _loaded_after(statement: str) -> dict[str, object]:
    """Run ``statement`` in a fresh interpreter; report the heavy modules and pulslam's."""
    probe = (
        f"{statement}\n"
        "import json, sys\n"
        f"heavy = [m for m in {HEAVY!r} if m in sys.modules]\n"
        "own = sorted(m for m in sys.modules if m.startswith('pulslam'))\n"
        "import gymnasium as gym\n"
        "print(json.dumps({'heavy': heavy, 'own': own,"
        " 'registered': 'pulslam/Explore-v0' in gym.registry}))\n"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-c", probe], env=env, check=True,
                         capture_output=True, text=True, timeout=120)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_import_pulslam_registers_env_without_heavy_modules() -> None:
    seen = _loaded_after("import pulslam")
    assert seen["registered"] is True
    assert seen["heavy"] == []
    assert seen["own"] == ["pulslam", "pulslam.registration"]


def test_import_config_pulls_no_heavy_module() -> None:
    seen = _loaded_after("import pulslam.config")
    assert seen["heavy"] == []
    assert "pulslam.sims.raycast" not in seen["own"]


def test_registration_is_idempotent_and_points_at_the_env_class() -> None:
    import gymnasium as gym

    import pulslam
    import pulslam.env
    from pulslam.config import PulslamConfig

    pulslam.register()
    pulslam.env.register()
    pulslam.register()
    spec = gym.spec(pulslam.ENV_ID)
    assert spec.entry_point == "pulslam.env:ExplorationEnv"
    assert spec.max_episode_steps == PulslamConfig().env.max_episode_steps == 5000


def test_sims_names_still_import_lazily() -> None:
    from pulslam import sims
    from pulslam.sims import Simulator, load_world
    from pulslam.sims.simulator import Simulator as Direct

    assert Simulator is Direct
    assert load_world("env1").name == "env1"
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        _ = sims.nope

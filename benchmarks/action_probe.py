"""What the action sets allow: a scripted driver that follows the frontier guide.

A fixed rule (no learning) drives the ``pul`` preset's agent — the frontier guide's bearing
plus a crude scan reflex — once with the paper's three actions and once with the extended
set (in-place turns added). It asks whether the action space can pass the worlds' doors and
clutter at all, independently of any trained policy. Rule, per step:

- no goal: turn (left arc for ``paper``, in-place left for ``extended``);
- something within ``reflex`` metres in the front ±15°: turn toward the more open side;
- bearing beyond ±0.6 rad: turn toward it; beyond ±0.15 rad: arc toward it; else forward.

Writes ``benchmarks/results/action_probe.json``.

    python benchmarks/action_probe.py [--backend gtsam] [--max-time 600] [--worlds env2,env3]
"""

from __future__ import annotations

import argparse
import json
from datetime import date
from pathlib import Path

import numpy as np
from provenance import short_commit

from pulslam.config import load_config
from pulslam.env import ExplorationEnv

ROOT = Path(__file__).resolve().parents[1]
WORLDS = "env2,env3,env4,tb3_house,lab"


def scripted_action(obs: dict[str, np.ndarray], extended: bool, reflex: float) -> int:
    """The rule of the module notes; actions 0 fwd, 1 left arc, 2 right arc, 3/4 spins."""
    g, lid = obs["guide"], obs["lidar"]
    left, right = (3, 4) if extended else (1, 2)
    if g[3] > 0.5:
        return left
    front = float(min(lid[0], lid[1], lid[-1])) * 3.5
    if front < reflex:
        return left if lid[6] > lid[18] else right
    bearing = float(np.arctan2(g[1], g[0]))
    if abs(bearing) > 0.6:
        return left if bearing > 0 else right
    if bearing > 0.15:
        return 1
    if bearing < -0.15:
        return 2
    return 0


def episode(world: str, actions: str, backend: str, max_time: float, seed: int,
            reflex: float) -> dict[str, object]:
    """One scripted episode; the agent's own termination (explored, stagnation, collision)."""
    cfg = load_config(ROOT / "pulslam" / "presets" / "pul.yaml",
                      overrides=[f"env.actions={actions}", "env.start=world",
                                 "env.collision_clearance=0"])
    env = ExplorationEnv(world, backend=backend, config=cfg, seed=seed)
    obs, info = env.reset(seed=seed)
    reason = "timeout"
    while env.run.time < max_time - 1e-9:
        obs, _, terminated, _, info = env.step(scripted_action(obs, actions == "extended",
                                                               reflex))
        if terminated:
            reason = str(info["termination_reason"])
            break
    return {"world": world, "actions": actions, "seed": seed, "reason": reason,
            "time_s": round(float(env.run.time), 1),
            "completeness": round(env.run.completeness(), 4),
            "path_m": round(float(env.run.path_length), 1)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backend", default="gtsam")
    parser.add_argument("--max-time", type=float, default=600.0)
    parser.add_argument("--worlds", default=WORLDS)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--reflex", type=float, default=0.35, help="m")
    args = parser.parse_args()
    rows = []
    for world in args.worlds.split(","):
        for actions in ("paper", "extended"):
            row = episode(world, actions, args.backend, args.max_time, args.seed, args.reflex)
            rows.append(row)
            print(json.dumps(row), flush=True)
    rev = short_commit()
    out = {"date": date.today().isoformat(), "commit": rev, "backend": args.backend,
           "max_time": args.max_time, "reflex": args.reflex, "episodes": rows}
    (ROOT / "benchmarks" / "results").mkdir(exist_ok=True)
    (ROOT / "benchmarks" / "results" / "action_probe.json").write_text(
        json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()

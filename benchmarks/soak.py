"""Soak test: many env steps over many episodes with the ``gtsam`` backend.

Steps ``pulslam/Explore-v0`` (``gymnasium.make``, so the 5,000-step ``TimeLimit`` applies) with
a seeded scripted driver (forward unless the front is near a wall, then turn towards the
clearer side; a random action with probability ``--epsilon``) and resets on every episode end.
An exception raised by ``step``/``reset`` is counted against its episode, the env is rebuilt
and the run goes on. Reported, per 10,000-step block: steps/s (wall clock and process CPU),
resident memory (RSS, from ``/proc/self/statm``) at the block's end and episodes finished.

Goals (issue 10): RSS after warm-up (the first block) grows by < 50 MB over the run, no
episode raises, steps/s does not decay (last block vs first block after warm-up).

    python benchmarks/soak.py [--steps 200000] [--block 10000] [--world env1]
        [--backend gtsam] [--seed 0] [--epsilon 0.2] [--set lsd.alpha=0.9995 ...]
        [--json benchmarks/results/soak.json]
"""

from __future__ import annotations

import os

# single thread: must be set before numpy / numba / torch load their thread pools
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import gc  # noqa: E402
import time  # noqa: E402
import traceback  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import pulslam.env  # noqa: E402, F401  (registers pulslam/Explore-v0)
from pulslam.atomic import write_json  # noqa: E402
from pulslam.env import ENV_ID  # noqa: E402

_PAGE = os.sysconf("SC_PAGE_SIZE")


def rss_mb() -> float:
    """Resident set size of this process, MB (1e6 bytes)."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * _PAGE / 1e6


def scripted_action(lidar: np.ndarray, rng: np.random.Generator, epsilon: float) -> int:
    """Forward unless the front (±15°) is within ~0.45 m; then turn to the clearer side."""
    if rng.random() < epsilon:
        return int(rng.integers(3))
    n = lidar.shape[0]
    front = min(lidar[0], lidar[1], lidar[-1])
    if front * 3.5 > 0.45:
        return 0
    left = float(np.mean(lidar[1 : n // 2]))
    right = float(np.mean(lidar[n // 2 + 1 :]))
    return 1 if left >= right else 2


def soak(steps: int, block: int, world: str, backend: str, seed: int,
         epsilon: float, overrides: list[str]) -> dict[str, Any]:
    def make() -> Any:
        return gym.make(ENV_ID, world=world, backend=backend, overrides=overrides)

    env = make()
    rng = np.random.default_rng(seed)
    episode = 0
    obs, _ = env.reset(seed=seed)
    ep_steps = 0
    exceptions: list[dict[str, Any]] = []
    reasons: dict[str, int] = {}
    episode_lengths: list[int] = []
    blocks: list[dict[str, Any]] = []
    t0, c0, e0 = time.perf_counter(), time.process_time(), 0
    for i in range(1, steps + 1):
        try:
            obs, _, term, trunc, info = env.step(scripted_action(obs["lidar"], rng, epsilon))
            ep_steps += 1
            if term or trunc:
                reason = info.get("termination_reason") or ("time_limit" if trunc else "?")
                reasons[reason] = reasons.get(reason, 0) + 1
                episode_lengths.append(ep_steps)
                episode += 1
                ep_steps = 0
                obs, _ = env.reset(seed=seed + episode)
        except Exception as err:  # counted, not fatal: the soak measures how often
            exceptions.append({"episode": episode, "step": ep_steps, "error": repr(err),
                               "traceback": traceback.format_exc(limit=5)})
            env.close()
            env = make()
            episode += 1
            ep_steps = 0
            obs, _ = env.reset(seed=seed + episode)
        if i % block == 0 or i == steps:
            gc.collect()
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            n = i - (blocks[-1]["end_step"] if blocks else 0)
            blocks.append({
                "end_step": i,
                "steps": n,
                "steps_per_s": n / wall,
                "cpu_steps_per_s": n / cpu if cpu > 0 else float("nan"),
                "rss_mb": rss_mb(),
                "episodes_finished": episode - e0,
            })
            b = blocks[-1]
            print(f"{b['end_step']:>8} {b['steps_per_s']:>9.0f} {b['cpu_steps_per_s']:>11.0f} "
                  f"{b['rss_mb']:>8.1f} {b['episodes_finished']:>8}", flush=True)
            t0, c0, e0 = time.perf_counter(), time.process_time(), episode
    env.close()
    trend = _trend([b["cpu_steps_per_s"] for b in blocks[1:]], [b["end_step"] for b in blocks[1:]])
    warm = blocks[0]
    last = blocks[-1]
    steady = blocks[1:] if len(blocks) > 1 else blocks
    return {
        "benchmark": "soak",
        "world": world,
        "backend": backend,
        "seed": seed,
        "epsilon": epsilon,
        "overrides": overrides,
        "steps": steps,
        "block": block,
        "episodes": episode,
        "episodes_by_reason": reasons,
        "mean_episode_steps": float(np.mean(episode_lengths)) if episode_lengths else None,
        "exceptions": len(exceptions),
        "exception_details": exceptions[:20],
        "rss_after_warmup_mb": warm["rss_mb"],
        "rss_final_mb": last["rss_mb"],
        "rss_max_mb": max(b["rss_mb"] for b in blocks),
        "rss_growth_mb": last["rss_mb"] - warm["rss_mb"],
        "steps_per_s_first": steady[0]["steps_per_s"],
        "steps_per_s_last": steady[-1]["steps_per_s"],
        "cpu_steps_per_s_first": steady[0]["cpu_steps_per_s"],
        "cpu_steps_per_s_last": steady[-1]["cpu_steps_per_s"],
        "cpu_steps_per_s_trend": trend,
        "max_episode_steps": max(episode_lengths, default=0),
        "blocks": blocks,
    }


def _trend(rates: list[float], at: list[int]) -> dict[str, float]:
    """Decay check robust to a shared machine: process-CPU steps/s of the blocks after warm-up,
    median of the first and of the last quarter, and the least-squares slope (% of the mean per
    100,000 steps). Wall-clock rates swing with other processes' load."""
    if len(rates) < 2:
        return {}
    q = max(1, len(rates) // 4)
    slope = float(np.polyfit(np.asarray(at, dtype=float), np.asarray(rates), 1)[0])
    mean = float(np.mean(rates))
    return {
        "median_first_quarter": float(np.median(rates[:q])),
        "median_last_quarter": float(np.median(rates[-q:])),
        "slope_percent_per_100k_steps": 100.0 * slope * 1e5 / mean,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200_000)
    parser.add_argument("--block", type=int, default=10_000)
    parser.add_argument("--world", default="env1")
    parser.add_argument("--backend", default="gtsam")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--epsilon", type=float, default=0.2,
                        help="probability of a random action instead of the scripted one")
    parser.add_argument("--set", action="append", default=None, metavar="KEY=VALUE",
                        help="config override (repeatable); default lsd.alpha=0.9995, the "
                        "value docs/environment.md found to separate driving from being stuck "
                        "(the paper's 0.98 ends nearly every episode after ~10 steps)")
    parser.add_argument("--json", default=str(Path(__file__).parent / "results" / "soak.json"))
    args = parser.parse_args()
    if args.steps < 1 or args.block < 1:
        parser.error("--steps and --block must be >= 1")
    print(f"soak: {args.steps} steps, {args.backend} on {args.world}, blocks of {args.block}")
    print(f"{'step':>8} {'steps/s':>9} {'cpu steps/s':>11} {'RSS MB':>8} {'episodes':>8}")
    overrides = ["lsd.alpha=0.9995"] if args.set is None else args.set
    result = soak(args.steps, args.block, args.world, args.backend, args.seed, args.epsilon,
                  overrides)
    print(f"episodes {result['episodes']} (by reason {result['episodes_by_reason']}), "
          f"exceptions {result['exceptions']}")
    print(f"RSS after warm-up {result['rss_after_warmup_mb']:.1f} MB, final "
          f"{result['rss_final_mb']:.1f} MB, growth {result['rss_growth_mb']:+.1f} MB "
          f"(goal < 50), max {result['rss_max_mb']:.1f} MB")
    print(f"steps/s first block after warm-up {result['steps_per_s_first']:.0f}, last "
          f"{result['steps_per_s_last']:.0f} (cpu {result['cpu_steps_per_s_first']:.0f} → "
          f"{result['cpu_steps_per_s_last']:.0f})")
    trend = result["cpu_steps_per_s_trend"]
    if trend:
        print(f"cpu steps/s median first quarter {trend['median_first_quarter']:.0f}, last "
              f"quarter {trend['median_last_quarter']:.0f}, slope "
              f"{trend['slope_percent_per_100k_steps']:+.1f} % per 100k steps")
    write_json(args.json, result)
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()

"""Environment speed: ``ExplorationEnv`` steps per second with random actions, per backend.

Single thread, one environment, env4 by default. Episodes that terminate (collision, LSD) are
reset and the reset time is counted. Prints a table (wall-clock and process-CPU steps/s; on a
shared machine the CPU figure is what an idle core gives) and writes JSON.

    python benchmarks/bench_env.py [--world env4] [--steps 5000] [--backends gtsam,oracle]
        [--json bench_env.json] [--no-lsd]

Goals (issue 4): >= 1,000 steps/s with ``gtsam`` (at least 400), >= 5,000 with ``oracle``.
"""

from __future__ import annotations

import os

# single thread: must be set before numpy / numba / torch load their thread pools
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from pulslam.atomic import write_json  # noqa: E402
from pulslam.env import ExplorationEnv  # noqa: E402
from pulslam.slam.base import backend_names  # noqa: E402


def bench(world: str, backend: str, steps: int, seed: int, lsd: bool) -> dict[str, float]:
    """Time ``steps`` random-action steps (after a 200-step warm-up that JIT-compiles)."""
    env = ExplorationEnv(world=world, backend=backend, lsd=lsd, seed=seed)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    for _ in range(200):  # warm-up (numba compile, caches)
        _, _, term, trunc, _ = env.step(int(rng.integers(3)))
        if term or trunc:
            env.reset()
    env.reset(seed=seed + 1)
    episodes = 1
    t0 = time.perf_counter()
    c0 = time.process_time()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(int(rng.integers(3)))
        if term or trunc:
            env.reset()
            episodes += 1
    elapsed = time.perf_counter() - t0
    cpu = time.process_time() - c0
    return {
        "world": world,
        "backend": backend,
        "steps": steps,
        "episodes": episodes,
        "seconds": elapsed,
        "steps_per_s": steps / elapsed,
        "ms_per_step": 1e3 * elapsed / steps,
        "cpu_seconds": cpu,
        "cpu_steps_per_s": steps / cpu,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--world", default="env4")
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--backends", default=",".join(backend_names()))
    parser.add_argument("--json", default="benchmarks/results/bench_env.json")
    parser.add_argument("--no-lsd", action="store_true", help="disable LSD termination")
    args = parser.parse_args()
    rows = [bench(args.world, b, args.steps, args.seed, not args.no_lsd)
            for b in args.backends.split(",") if b]
    print(f"{'backend':<10} {'world':<6} {'steps':>6} {'episodes':>8} {'steps/s':>9} "
          f"{'ms/step':>8} {'cpu steps/s':>11}")
    for r in rows:
        print(f"{r['backend']:<10} {r['world']:<6} {r['steps']:>6} {r['episodes']:>8} "
              f"{r['steps_per_s']:>9.0f} {r['ms_per_step']:>8.3f} {r['cpu_steps_per_s']:>11.0f}")
    print("steps/s = wall clock; cpu steps/s = process CPU time (what an idle core would give)")
    write_json(args.json, {"benchmark": "bench_env", "results": rows})


if __name__ == "__main__":
    main()

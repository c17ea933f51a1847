"""Cost of recording episode traces: process-CPU ms per step with and without a trace.

One frontier episode per setting on the same world and seed (the trace does not change the
episode: same steps, same completeness, checked), plus the cost of the per-step completeness
of the trace (:class:`pulslam.trace.CompletenessMeter`) against recomputing
:meth:`pulslam.run.ExplorationRun.completeness` every step. Process-CPU time, so a shared
machine inflates the figures less than wall-clock would. Prints a table and writes JSON.

    python benchmarks/bench_trace.py [--world env2] [--max-time 60] [--backend gtsam]
        [--json benchmarks/results/bench_trace.json]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402
from typing import Any  # noqa: E402

from pulslam.atomic import write_json  # noqa: E402
from pulslam.config import load_config  # noqa: E402
from pulslam.evaluate import make_method_explorer  # noqa: E402
from pulslam.explore.runner import run_episode  # noqa: E402
from pulslam.run import ExplorationRun  # noqa: E402
from pulslam.trace import CompletenessMeter  # noqa: E402


def episode(world: str, backend: str, max_time: float, trace: bool) -> dict[str, Any]:
    """One seeded frontier episode; CPU ms per step."""
    cfg = load_config()
    run = ExplorationRun(world, backend, cfg, seed=0)
    run.reset(seed=0)
    explorer = make_method_explorer("frontier", cfg, seed=0)
    c0 = time.process_time()
    result = run_episode(run, explorer, max_time=max_time, trace=trace)
    cpu = time.process_time() - c0
    steps = int(result.metrics.steps)
    return {"trace": trace, "steps": steps, "cpu_ms_per_step": 1e3 * cpu / max(steps, 1),
            "completeness": float(result.metrics.completeness)}


def completeness_cost(world: str, backend: str, steps: int) -> dict[str, float]:
    """CPU ms of one completeness evaluation: the run's own against the trace's meter."""
    cfg = load_config()
    run = ExplorationRun(world, backend, cfg, seed=0)
    run.reset(seed=0)
    explorer = make_method_explorer("frontier", cfg, seed=0)
    explorer.reset(run)
    meter = CompletenessMeter(run)
    own = metered = 0.0
    for _ in range(steps):
        cmd = explorer.command(run)
        if cmd is None:
            break
        run.step(*cmd)
        c0 = time.process_time()
        a = run.completeness()
        own += time.process_time() - c0
        c0 = time.process_time()
        b = meter(run.grid)
        metered += time.process_time() - c0
        if a != b:
            raise SystemExit(f"meter {b!r} differs from the run's completeness {a!r}")
    return {"run_completeness_ms": 1e3 * own / steps, "meter_ms": 1e3 * metered / steps}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--world", default="env2")
    parser.add_argument("--backend", default="gtsam")
    parser.add_argument("--max-time", type=float, default=60.0)
    parser.add_argument("--json", default="benchmarks/results/bench_trace.json")
    args = parser.parse_args()
    episode(args.world, args.backend, 4.0, True)  # warm-up: numba compile, caches
    rows = [episode(args.world, args.backend, args.max_time, t) for t in (False, True, False,
                                                                           True)]
    if len({(r["steps"], r["completeness"]) for r in rows}) != 1:
        raise SystemExit("a trace changed the episode: " + repr(rows))
    costs = completeness_cost(args.world, args.backend, 100)
    plain = min(r["cpu_ms_per_step"] for r in rows if not r["trace"])
    traced = min(r["cpu_ms_per_step"] for r in rows if r["trace"])
    print(f"{args.world}, {args.backend}, frontier, {rows[0]['steps']} steps (best of 2)")
    print(f"{'':28}{'CPU ms/step':>12}")
    print(f"{'without trace':28}{plain:12.2f}")
    print(f"{'with trace':28}{traced:12.2f}")
    print(f"{'run.completeness() per call':28}{costs['run_completeness_ms']:12.2f}")
    print(f"{'CompletenessMeter per call':28}{costs['meter_ms']:12.2f}")
    write_json(args.json, {"world": args.world, "backend": args.backend, "episodes": rows,
                           "without_trace_ms": plain, "with_trace_ms": traced, **costs})


if __name__ == "__main__":
    main()

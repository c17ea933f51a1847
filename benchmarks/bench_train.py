"""Training throughput: env steps per wall second of ``pulslam.train`` (PPO + the real env).

Runs a short training of one variant (default ``full`` on env1 with the ``gtsam`` backend, the
Table 1 hyperparameters, ``n_envs`` parallel ``SubprocVecEnv`` workers) into a temporary folder
and reports steps/s over the whole ``learn`` call (env stepping, SLAM, rollouts and the PPO
updates), the projected wall time of the paper's 350,000-step budget, and the episode count.

    python benchmarks/bench_train.py [--timesteps 8192] [--n-envs 2] [--variant full]
        [--backend gtsam] [--world env1] [--torch-threads 1] [--json FILE]
    python benchmarks/bench_train.py --preset pul [--backend gtsam]   # a preset's settings
    python benchmarks/bench_train.py --preset pul --no-warm-start      # PPO throughput only

Goal (issue 6): 350k steps in <= 15 min (>= 389 steps/s), at least <= 30 min (>= 195 steps/s).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from rich.console import Console
from rich.table import Table

from pulslam.atomic import write_json
from pulslam.train import default_n_envs, train
from pulslam.training.envs import default_workers

PAPER_BUDGET = 350_000


def bench(variant: str, backend: str, world: str, timesteps: int, n_envs: int, seed: int,
          torch_threads: int | None, overrides: tuple[str, ...] = (),
          preset: str = "", n_workers: int | None = None) -> dict[str, float | int | str]:
    """One short training run; returns the measured numbers."""
    from pulslam.training.variants import variant_config

    rollout = variant_config(variant, None, list(overrides)).train.rollout
    with tempfile.TemporaryDirectory(prefix="bench_train_") as tmp:
        result = train(Path(tmp) / "run", variant, world=world, backend=backend,
                       timesteps=timesteps, seed=seed, n_envs=n_envs,
                       n_workers=n_workers, torch_threads=torch_threads,
                       overrides=(*overrides, "train.eval_every=0"))
    sps = result.steps_per_second
    return {
        "preset": preset,
        "variant": variant,
        "backend": backend,
        "world": world,
        "n_envs": n_envs,
        "n_workers": n_workers if n_workers is not None else default_workers(n_envs),
        "rollout": rollout,
        "timesteps": result.timesteps,
        "episodes": result.episodes,
        "seconds": result.elapsed,
        "steps_per_s": sps,
        "projected_350k_min": PAPER_BUDGET / sps / 60 if sps > 0 else float("inf"),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timesteps", type=int, default=8192)
    parser.add_argument("--n-envs", type=int, default=default_n_envs())
    parser.add_argument("--variant", default="full")
    parser.add_argument("--backend", default="gtsam")
    parser.add_argument("--world", default="env1")
    parser.add_argument("--workers", type=int, default=None,
                        help="processes stepping the envs [default: one per env, at most cores]")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="config override after the preset's (e.g. train.n_steps=512)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--torch-threads", type=int, default=1)
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--preset", default="",
                        help="train with a named preset's config and world (--backend wins)")
    parser.add_argument("--no-warm-start", action="store_true",
                        help="skip the preset's behaviour-cloning warm start and DAgger (PPO "
                        "throughput only; the warm start's own time is in the run's log)")
    args = parser.parse_args()
    overrides: tuple[str, ...] = ()
    variant, world = args.variant, args.world
    if args.preset:
        from pulslam.presets import load_preset, preset_overrides
        from pulslam.vocabulary import training_variant

        chosen, _ = load_preset(args.preset)
        overrides = tuple(preset_overrides(chosen))
        if args.no_warm_start:
            overrides += ("train.pretrain_steps=0", "train.dagger_rounds=0")
        variant = training_variant(chosen.variant)[0]
        world = str(chosen.run.get("world", world))
    overrides += tuple(args.set)
    row = bench(variant, args.backend, world, args.timesteps, args.n_envs, args.seed,
                args.torch_threads, overrides, args.preset, args.workers)
    table = Table(title="pulslam train throughput")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    for key, value in row.items():
        table.add_row(key, f"{value:.1f}" if isinstance(value, float) else str(value))
    Console().print(table)
    if args.json is not None:
        write_json(args.json, row)


if __name__ == "__main__":
    main()

"""``pulslam explore``: run one exploration episode with a classical method.

Writes ``metrics.json`` (time, path length, completeness, coverage, collisions, steps,
ATE, termination reason, planning cost, the settings used, the command that replays it and
the SHA-256 digests of the policy, the effective config and the world), ``trace.npz`` +
``trace.csv`` (every step: :mod:`pulslam.trace`) and ``map.<fmt>`` (the final SLAM map with
the true and estimated trajectories, drawn from the trace) into ``--out``.

The seed decides the episode: the simulator's noise, the explorer's sampling and, unless
``--start`` is given, the start pose (the world's start pose ``seed mod K``). An evaluation's
trial with seed ``S`` is therefore ``pulslam explore --seed S`` with the same world, method,
time cap, backend and config (``episodes.csv`` holds that command per row).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from pulslam.commands._common import output_folder, parse_start
from pulslam.errors import InvalidArgumentError


def explore(
    world: Annotated[str, typer.Option("--world", help="built-in world name or world file")],
    out: Annotated[Path, typer.Option("--out", help="output folder")],
    method: Annotated[
        str, typer.Option("--method", help="frontier | rrt | pul | dasl | policy")
    ] = "frontier",
    policy: Annotated[
        str | None,
        typer.Option(help="model of pul/dasl/policy: a shipped name, run folder or .zip"),
    ] = None,
    backend: Annotated[str, typer.Option(help="SLAM backend: gtsam | odometry | oracle")] = (
        "gtsam"
    ),
    seed: Annotated[int, typer.Option(
        help="seed of the episode (noise, sampling, start pose); an evaluate trial's seed "
        "replays that trial")] = 0,
    max_time: Annotated[
        float, typer.Option("--max-time", help="common time cap, simulated s")
    ] = 1000.0,
    start: Annotated[
        str | None, typer.Option(help="start pose x,y,theta (m, m, rad) [default: the "
                                 "world's start pose number seed mod K]")
    ] = None,
    config: Annotated[Path | None, typer.Option(help="YAML config file")] = None,
    set_: Annotated[
        list[str] | None, typer.Option("--set", help="config override key=value")
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="overwrite earlier results")] = False,
    figure_format: Annotated[
        str, typer.Option("--figure-format", help="format of map.<fmt>: png | pdf | svg")
    ] = "png",
    dpi: Annotated[int, typer.Option(help="resolution of raster figures")] = 150,
) -> None:
    """Explore WORLD with one method (frontier, RRT or a trained policy); write metrics.json,
    trace.npz/.csv and map.png."""
    from pulslam.plots.style import check_dpi, check_format

    figure_format = check_format(figure_format, "--figure-format")
    dpi = check_dpi(dpi, "--dpi")
    from pulslam.config import load_config
    from pulslam.evaluate import make_method_explorer
    from pulslam.evaluation.spec import explore_command

    cfg = load_config(config, tuple(set_ or ()))
    # An unknown method or unreadable policy fails here, before the folder is created.
    make_method_explorer(method, cfg, seed=seed, model=policy)
    start_pose = parse_start(start)
    from pulslam.sims import load_world
    from pulslam.slam.base import backend_names, make_backend

    loaded = load_world(world)  # a bad world or backend fails before --out is created
    if backend not in backend_names():
        make_backend(backend)
    if not (math.isfinite(max_time) and max_time > 0):
        raise InvalidArgumentError(f"--max-time {max_time!r}: must be a positive number of "
                                   "simulated seconds")
    if start_pose is not None and not loaded.is_free_pose(start_pose[0], start_pose[1]):
        raise InvalidArgumentError(f"--start {start!r} puts the robot inside an obstacle or "
                                   f"off the map of world {loaded.name!r}")
    command = explore_command(world, method, seed, max_time, backend, str(out), policy=policy,
                              config_path=None if config is None else str(config),
                              overrides=tuple(set_ or ()), start=start_pose)
    with output_folder(out, "metrics.json", force, kind="explore") as out_dir:
        summary = explore_episode(
            loaded, method, backend, seed, max_time, start_pose, cfg, out_dir, model=policy,
            figure_format=figure_format, dpi=dpi, command=command,
        )
    _print_summary(summary, out_dir)


def explore_episode(
    world: Any,
    method: str,
    backend: str,
    seed: int,
    max_time: float,
    start: Any,
    config: Any,
    out_dir: Path,
    model: str | None = None,
    figure_format: str = "png",
    dpi: int = 150,
    command: str | None = None,
) -> dict[str, Any]:
    """Run one episode and write ``metrics.json``, ``trace.npz``/``.csv`` and
    ``map.<figure_format>``; return the summary dict.

    ``method`` is ``frontier``, ``rrt``, ``pul``, ``dasl`` or ``policy``; ``model`` selects the
    policy of the RL methods (default: their shipped policy).
    """
    import numpy as np

    from pulslam.atomic import write_json
    from pulslam.evaluate import make_method_explorer
    from pulslam.evaluation.results import config_digest, policy_digest, world_digest
    from pulslam.evaluation.spec import METHODS, trial_start
    from pulslam.explore.runner import run_episode
    from pulslam.plots.maps import plot_trace_map
    from pulslam.run import ExplorationRun

    explorer = make_method_explorer(method, config, seed=seed, model=model)
    if start is None:  # the seed picks the start pose, as in an evaluation's trial
        start = trial_start(world, seed)
    run = ExplorationRun(world, backend=backend, config=config, seed=seed, start=start)
    run.reset(seed=seed)
    meta = {"world": run.world.name, "method": method, "backend": backend, "seed": seed,
            "max_time": max_time, "policy": model}
    result = run_episode(run, explorer, max_time=max_time, trace=True, trace_meta=meta)
    summary = result.to_dict()
    policy_model = model or METHODS.get(method, ("", None))[1]  # None: not a policy method
    plan = np.asarray(getattr(explorer, "planning_seconds", []), dtype=np.float64) * 1e3
    blacklist = getattr(explorer, "blacklist", [])
    summary.update(
        world=run.world.name,
        method=method,
        backend=backend,
        seed=seed,
        max_time=max_time,
        start=np.asarray(run.true_path[0]).tolist(),
        finished_by_itself=result.termination_reason == "finished",
        decisions=int(plan.size),
        planning_ms_mean=float(plan.mean()) if plan.size else 0.0,
        planning_ms_max=float(plan.max()) if plan.size else 0.0,
        blacklisted_goals=[np.asarray(b).tolist() for b in blacklist],
        config=config.explore.model_dump(),
        command=command,
        policy=policy_model,
        policy_digest=None if policy_model is None else policy_digest(policy_model),
        config_digest=config_digest(config),
        world_digest=world_digest(run.world),
    )
    write_json(out_dir / "metrics.json", summary)
    result.trace.save(out_dir / "trace")
    plot_trace_map(result.trace, out_dir / f"map.{figure_format}",
                   title=map_title(summary), dpi=dpi,
                   goals=np.asarray(blacklist) if len(blacklist) else None)
    return summary


def map_title(summary: dict[str, Any]) -> str:
    """A readable title of an episode's map: method, world, seed and how it went."""
    how = "ended by itself" if summary.get("finished_by_itself") else str(
        summary.get("termination_reason", ""))
    return (f"{summary.get('method')} on {summary.get('world')} (seed {summary.get('seed')}): "
            f"{100 * float(summary.get('completeness', 0.0)):.1f} % complete after "
            f"{float(summary.get('time_s', 0.0)):.0f} s, {how}")


def _print_summary(summary: dict[str, Any], out_dir: Path) -> None:
    table = Table(title=f"pulslam explore → {out_dir}")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    for key in ("world", "method", "backend", "seed", "termination_reason", "time_s", "path_m",
                "completeness", "coverage", "collisions", "steps", "ate_rmse",
                "planning_ms_mean", "wall_seconds"):
        value = summary.get(key)
        table.add_row(key, f"{value:.4g}" if isinstance(value, float) else str(value))
    Console().print(table)


def register(app: typer.Typer) -> None:
    """Add ``pulslam explore`` to ``app``."""
    app.command("explore")(explore)

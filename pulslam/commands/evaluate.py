"""``pulslam evaluate``: methods × worlds × trials → episodes.csv, Table 2 and figures."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console

from pulslam.errors import CheckpointError, InvalidArgumentError

FLAGS = {"worlds": "--worlds", "methods": "--methods", "trials": "--trials", "seed": "--seed",
         "max_time": "--max-time", "jobs": "--jobs", "executor": "--executor",
         "policy_paths": "--policy", "model": "--policy", "out": "--out"}
"""Library parameter → the flag that sets it (library errors name the parameter)."""


def as_flag_error(err: InvalidArgumentError) -> InvalidArgumentError:
    """The same error worded with the command-line flag instead of the parameter name."""
    text = str(err)
    name, sep, rest = text.partition(":")
    if sep and name in FLAGS:
        return InvalidArgumentError(f"{FLAGS[name]}:{rest}")
    return err


def _names(text: str, option: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    if not names:
        raise InvalidArgumentError(f"{option}: give a comma-separated list, got {text!r}")
    return names


def shipped_missing(methods: tuple[str, ...], policy_paths: dict[str, str]) -> list[str]:
    """RL methods whose shipped policy is not installed (and no override was given)."""
    from pulslam.evaluate import METHODS
    from pulslam.explore.policy import resolve_model

    missing = []
    for method in methods:
        shipped = METHODS.get(method, ("", None))[1]
        if shipped is None or method in policy_paths:
            continue
        try:
            resolve_model(shipped)
        except CheckpointError:
            missing.append(method)
    return missing


def print_table(rows: list[dict[str, Any]], spec: Any, table_format: str = "text") -> None:
    """The evaluation summary on stdout: an 80-column text table, or Markdown / CSV / JSON."""
    from pulslam.evaluation.report import format_table, summarise

    typer.echo(format_table(summarise(rows, spec), spec, table_format), nl=False)


def run_evaluation(
    worlds: tuple[str, ...],
    methods: tuple[str, ...],
    trials: int,
    seed: int,
    backend: str,
    jobs: int,
    max_time: float,
    out: Path,
    policy_paths: dict[str, str],
    config: Path | None,
    overrides: tuple[str, ...],
    executor: str = "process",
    ray_address: str | None = None,
    console: Console | None = None,
    force: bool = False,
    table_format: str = "text",
) -> list[dict[str, Any]]:
    """Shared by ``evaluate`` and ``demo``: skip RL methods without a shipped policy (saying
    so), run, print the table in ``table_format`` (on stdout; with a machine-readable format
    everything else goes to stderr)."""
    from pulslam.evaluate import EvalSpec, evaluate
    from pulslam.evaluation.report import TABLE_FORMATS

    if table_format not in TABLE_FORMATS:
        raise InvalidArgumentError(f"--format {table_format!r}: use one of "
                                   f"{', '.join(TABLE_FORMATS)}")
    console = console or Console(stderr=table_format != "text")
    missing = shipped_missing(methods, policy_paths)
    for method in missing:
        console.print(f"[yellow]note:[/] no shipped policy for {method!r}; it is left out "
                      "(train one with `pulslam train` and pass it with --policy/--dasl-policy)")
    kept = tuple(m for m in methods if m not in missing)
    spec = EvalSpec(
        worlds=worlds, methods=kept, trials=trials, seed=seed, backend=backend,
        max_time=max_time, policy_paths=policy_paths,
        config_path=str(config) if config else None, overrides=overrides,
    )
    try:  # arguments first, with the flags' names
        spec.validate()
        from pulslam.evaluation.executors import check_executor

        check_executor(executor, jobs)
    except InvalidArgumentError as err:
        raise as_flag_error(err) from None
    from pulslam.commands._common import check_out_folder

    check_out_folder(out, "evaluate", force, ("run.json",))
    with console.status("evaluating…") as status:

        def progress(row: dict[str, Any], done: int, total: int) -> None:
            status.update(f"evaluating… {done}/{total} episodes")
            console.print(
                f"  {row['world']:>10} {row['method']:>8} trial {row['trial']:>2} "
                f"(seed {row['seed']}): "
                f"{row['time_s']:7.1f} s, {row['path_m']:6.1f} m, "
                f"{100 * row['completeness']:5.1f} % ({row['termination_reason']})"
            )

        rows = evaluate(spec, out, jobs=jobs, executor=executor, ray_address=ray_address,
                        progress=progress, force=force)
    print_table(rows, spec, table_format)
    console.print(f"results in {out}/ (episodes.csv: a row and its replay command per "
                  "episode; table.md, figures)")
    return rows


def evaluate_cmd(
    out: Annotated[Path, typer.Option("--out", help="results folder")],
    worlds: Annotated[str, typer.Option(help="comma-separated worlds")] = "env2,env3,env4",
    methods: Annotated[
        str, typer.Option(help="comma-separated: frontier, rrt, dasl, pul")
    ] = "frontier,rrt,dasl,pul",
    trials: Annotated[int, typer.Option(help="trials per world × method")] = 10,
    seed: Annotated[int, typer.Option(help="base seed: trial i uses seed + i")] = 0,
    backend: Annotated[str, typer.Option(help="SLAM backend")] = "gtsam",
    jobs: Annotated[int | None, typer.Option(help="parallel processes (default: cores)")] = None,
    max_time: Annotated[float, typer.Option("--max-time", help="time cap, simulated s")] = 1000.0,
    policy: Annotated[
        str | None, typer.Option(help="model for 'pul' (default: shipped pul policy)")
    ] = None,
    dasl_policy: Annotated[
        str | None, typer.Option(help="model for 'dasl' (default: shipped dasl policy)")
    ] = None,
    executor: Annotated[str, typer.Option(help="process | ray")] = "process",
    ray_address: Annotated[
        str | None, typer.Option(help="existing Ray cluster (default: local instance)")
    ] = None,
    config: Annotated[Path | None, typer.Option(help="YAML config file")] = None,
    set_: Annotated[list[str] | None, typer.Option("--set", help="override key=value")] = None,
    force: Annotated[bool, typer.Option(
        "--force", help="write into a non-empty folder that holds no pulslam results")] = False,
    figure_format: Annotated[str, typer.Option(
        "--figure-format", help="also draw the figures as pdf or svg (png always)")] = "png",
    dpi: Annotated[int, typer.Option(help="resolution of the PNG figures")] = 150,
    table_format: Annotated[str, typer.Option(
        "--format", help="table on stdout: text (80 columns) | markdown | csv | json")] = "text",
) -> None:
    """Run every method on every world for N trials; write the Table 2 and figures to OUT.

    Trial i uses seed --seed + i in every world and method; `pulslam explore --seed S` with
    the same world, method, --max-time and config replays the trial of seed S (episodes.csv
    holds each row's command). Re-running with the same arguments skips finished episodes; a
    folder holding results of other arguments, other policy weights or other config/world
    content is refused, and so is a folder of other files (unless --force) or one another
    evaluation is writing.
    """
    from pulslam.evaluate import default_jobs
    from pulslam.plots.style import check_dpi, check_format

    figure_format = check_format(figure_format, "--figure-format")
    dpi = check_dpi(dpi, "--dpi")
    policy_paths = {k: v for k, v in (("pul", policy), ("dasl", dasl_policy)) if v}
    rows = run_evaluation(
        _names(worlds, "--worlds"), _names(methods, "--methods"), trials, seed, backend,
        jobs if jobs is not None else default_jobs(), max_time, out, policy_paths, config,
        tuple(set_ or ()), executor=executor, ray_address=ray_address, force=force,
        table_format=table_format,
    )
    if rows and (figure_format != "png" or dpi != 150):  # the report drew 150-dpi PNGs
        from pulslam.commands.plot import plot_results

        plot_results(out, fmt=figure_format, dpi=dpi)


def register(app: typer.Typer) -> None:
    """Add ``pulslam evaluate`` to ``app``."""
    app.command("evaluate")(evaluate_cmd)

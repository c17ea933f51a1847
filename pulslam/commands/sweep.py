"""``pulslam sweep``: a grid of training runs (seeds × variants × worlds × overrides)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table


def sweep_command(
    spec: Annotated[Path, typer.Argument(
        help="sweep spec (YAML: fixed settings and axes), or a shipped spec's name (ablation)",
        show_default=False)],
    out: Annotated[Path, typer.Option("--out", help="sweep folder: one run folder per cell")],
    executor: Annotated[str, typer.Option(help="local | ray")] = "local",
    address: Annotated[
        str | None, typer.Option(help="Ray cluster address (default: a local Ray instance)")
    ] = None,
    max_parallel: Annotated[
        int | None,
        typer.Option("--max-parallel",
                     help="cells at once (default: CPUs here or in the Ray cluster ÷ n_envs)"),
    ] = None,
    fixed: Annotated[
        list[str] | None,
        typer.Option("--fixed", help="set a fixed setting KEY=VALUE (timesteps=4096, "
                     "set.train.eval_every=2048); replaces an axis of that name"),
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="adopt a spec other than the one --out was run with")
    ] = False,
) -> None:
    """Train every cell of a sweep spec as a run folder under --out; re-run to resume."""
    from pulslam.errors import InvalidArgumentError
    from pulslam.sweep import run_sweep

    if max_parallel is not None and max_parallel < 1:
        raise InvalidArgumentError(f"--max-parallel must be >= 1, got {max_parallel}")
    console = Console(stderr=True)

    def progress(kind: str, data: dict[str, Any]) -> None:
        if kind == "skip":
            console.print(f"[dim]skip[/dim]  {data['cell']} (finished before)")
        elif kind == "start":
            console.print(f"start {data['cell']}")
        elif kind == "done":
            line = f"{data['status']:<11} {data['cell']} ({data['wall_seconds']:.1f} s)"
            console.print(line + (f": {data['error']}" if data["error"] else ""))

    result = run_sweep(spec, out, executor=executor, address=address,
                       max_parallel=max_parallel, force=force, fixed=tuple(fixed or ()),
                       on_event=progress)
    table = Table(title=f"pulslam sweep → {result.out}")
    for column in ("cell", "status", "timesteps", "best completeness", "wall (s)", "steps/s"):
        table.add_column(column, justify="left" if column in ("cell", "status") else "right",
                         overflow="fold")
    for row in result.rows:
        best = row.get("best_mean_completeness")
        table.add_row(row["cell"], row["status"], _text(row.get("timesteps")),
                      "" if best is None else f"{best:.3f}", _text(row.get("wall_seconds")),
                      _text(row.get("steps_per_second")))
    Console().print(table)
    console.print(f"summary: {result.out / 'summary.csv'}")
    if result.interrupted:
        console.print(f"interrupted: run the same command again to resume ({out})")
        raise SystemExit(130)
    if result.failed:
        console.print(f"{len(result.failed)} of {len(result.statuses)} cells failed "
                      f"(errors in {result.out / 'sweep.json'}, tracebacks in "
                      f"{result.out / 'logs'}); run the same command again to retry them")
        raise SystemExit(1)


def plot_groups(runs: list[Path], out: Path | None, key: str, band: str, window: int,
                force: bool) -> None:
    """``pulslam plot-training RUNS --group-by KEY``: mean ± band per group of runs."""
    from pulslam.errors import InvalidArgumentError, ResultsError
    from pulslam.plots.training import CurveGroup, RunCurves, plot_training_groups
    from pulslam.sweep.groups import group_runs
    from pulslam.training.episodes import read_episodes
    from pulslam.training.evaluation import read_evaluations

    if out is None:
        if len(runs) != 1 or not runs[0].is_dir():
            raise InvalidArgumentError("--out is required unless one sweep folder is given")
        slug = "".join(c if c.isalnum() or c in ".-" else "_" for c in key)
        out = runs[0] / f"training_by_{slug}.png"
    if out.exists() and not force:
        raise ResultsError(f"--out {out}: exists; pass --force to overwrite")
    groups = []
    for label, folders in group_runs(runs, key).items():
        members = []
        for folder in folders:
            rows = read_episodes(folder / "episodes.csv", strict=False)
            evaluations = [(e.timestep, e.mean_completeness) for e in read_evaluations(folder)]
            if rows:
                members.append(RunCurves(rows=rows, evaluations=evaluations))
        if members:
            variant = members[0].rows[0].variant if key == "variant" else label
            groups.append(CurveGroup(label=f"{key}={label}", variant=variant, runs=members))
    if not groups:
        raise ResultsError(f"no finished episodes to plot in {', '.join(map(str, runs))}")
    plot_training_groups(groups, out, window=window, band=band)
    Console().print(f"wrote {out}")


def _text(value: Any) -> str:
    return "" if value is None else str(value)


def register(app: typer.Typer) -> None:
    """Add ``pulslam sweep`` to ``app``."""
    app.command("sweep")(sweep_command)

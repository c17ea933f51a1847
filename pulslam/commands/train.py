"""``pulslam train`` (PPO of one agent or preset) and ``pulslam plot-training`` (its curves)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from pulslam.errors import InvalidArgumentError


def train_command(
    out: Annotated[Path, typer.Option("--out", help="run folder")],
    variant: Annotated[
        str | None,
        typer.Option(help="pul | dasl | dasl-lsd (older names full, baseline, lsd accepted; "
                     "required unless --preset or --resume)"),
    ] = None,
    preset: Annotated[
        str | None,
        typer.Option(help="named preset (pulslam config presets): a shipped policy's "
                     "variant, config and options, e.g. pul, dasl, paper"),
    ] = None,
    world: Annotated[str | None, typer.Option(help="training world [default: env1]")] = None,
    timesteps: Annotated[
        int | None,
        typer.Option(help="total env steps [default: train.total_timesteps = 350000]"),
    ] = None,
    seed: Annotated[int | None, typer.Option(help="seed [default: 0]")] = None,
    n_envs: Annotated[
        int | None, typer.Option("--n-envs", help="parallel envs [default: CPU cores]")
    ] = None,
    workers: Annotated[
        int | None, typer.Option(
            "--workers", help="processes stepping the envs; fewer than --n-envs steps blocks "
            "of envs in turn (same rollouts) [default: one per env, at most CPU cores]")
    ] = None,
    backend: Annotated[str | None, typer.Option(help="SLAM backend [default: gtsam]")] = None,
    config: Annotated[Path | None, typer.Option(help="YAML config file")] = None,
    set_: Annotated[
        list[str] | None, typer.Option("--set", help="config override key=value")
    ] = None,
    resume: Annotated[
        bool, typer.Option("--resume", help="continue the newest checkpoint in --out")
    ] = False,
    force: Annotated[
        bool, typer.Option("--force", help="replace a run already in --out")
    ] = False,
    progress: Annotated[
        bool, typer.Option("--progress/--no-progress",
                           help="a progress bar on a terminal, else plain progress lines")
    ] = True,
    progress_every: Annotated[
        float, typer.Option("--progress-every",
                            help="seconds between progress lines when stdout is not a terminal")
    ] = 30.0,
) -> None:
    """Train the PUL-SLAM agent (or an ablation) with PPO; Ctrl-C trains on the steps taken
    so far and saves a checkpoint at them.

    PPO trains whole rollouts (train.n_steps × n envs steps): a --timesteps that is not a
    whole number of them is rounded up, with a note. A world file is copied into the run
    folder, so --resume works from any directory.
    """
    from pulslam.train import train

    if resume and force:
        raise InvalidArgumentError("--resume and --force exclude each other")
    if not progress_every > 0:
        raise InvalidArgumentError(f"--progress-every {progress_every!r}: must be a positive "
                                   "number of seconds")
    overrides = tuple(set_ or ())
    if variant is not None:
        variant = _variant(variant)
    if preset is not None:
        from pulslam.presets import load_preset, preset_overrides

        if config is not None:
            raise InvalidArgumentError(
                "--preset and --config exclude each other; write the preset's settings into "
                f"the file instead (pulslam config show --preset {preset} --yaml)")
        chosen, note = load_preset(preset)
        if note:
            typer.echo(f"note: {note}", err=True)
        preset_variant = _variant(chosen.variant)
        if variant is not None and variant != preset_variant:
            raise InvalidArgumentError(
                f"--variant {variant!r} contradicts --preset {chosen.name!r} "
                f"(variant {chosen.variant!r}); leave --variant out")
        variant = preset_variant
        overrides = (*preset_overrides(chosen), *overrides)
        run = chosen.run
        world = run.get("world") if world is None else world
        backend = run.get("backend") if backend is None else backend
        seed = run.get("seed") if seed is None else seed
        n_envs = run.get("n_envs") if n_envs is None else n_envs
        workers = run.get("n_workers") if workers is None else workers
        timesteps = run.get("timesteps") if timesteps is None else timesteps
    result = train(
        out,
        variant,
        world=world,
        backend=backend,
        timesteps=timesteps,
        seed=seed,
        n_envs=n_envs,
        n_workers=workers,
        config_path=config,
        overrides=overrides,
        resume=resume,
        force=force,
        progress_bar=progress,
        progress_every=progress_every,
        notify=lambda message: typer.echo(f"note: {message}", err=True),
    )
    table = Table(title=f"pulslam train → {result.run_dir}")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    table.add_row("timesteps", f"{result.timesteps}")
    if result.start_timestep:
        table.add_row("resumed from", f"{result.start_timestep}")
    table.add_row("episodes", f"{result.episodes}")
    table.add_row("wall time (s)", f"{result.elapsed:.1f}")
    table.add_row("env steps / s", f"{result.steps_per_second:.1f}")
    table.add_row("model", str(result.model_path))
    console = Console(stderr=result.interrupted)
    console.print(table)
    _plot_run(result.run_dir)
    if result.interrupted:
        console.print(
            f"interrupted: checkpoint at timestep {result.timesteps} saved; continue with "
            f"pulslam train --out {result.run_dir} --resume"
        )
        # SystemExit, not KeyboardInterrupt: typer turns the latter into a return value that
        # ``standalone_mode=False`` hands back instead of exiting.
        raise SystemExit(130)


def _variant(name: str) -> str:
    """The training variant of an agent name; a note on stderr for an older name."""
    from pulslam.vocabulary import training_variant

    variant, note = training_variant(name)
    if note:
        typer.echo(f"note: {note}; runs record the variant as {variant!r}", err=True)
    return variant


def _plot_run(run_dir: Path) -> None:
    """Write ``run_dir/training.png`` (this run's curves) if it has finished episodes."""
    from pulslam.plots.training import Curve, plot_training
    from pulslam.training.checkpoints import EPISODES_FILE
    from pulslam.training.episodes import read_episodes

    rows = read_episodes(run_dir / EPISODES_FILE, strict=False)
    if rows:
        curve = Curve(label=rows[0].variant, variant=rows[0].variant, rows=rows)
        plot_training([curve], run_dir / "training.png", window=min(50, max(1, len(rows) // 10)))


def plot_training_command(
    runs: Annotated[
        list[Path], typer.Argument(help="run folders (or episodes.csv files)", show_default=False)
    ],
    out: Annotated[
        Path | None,
        typer.Option("--out", help="PNG to write (default with --group-by and one sweep "
                     "folder: DIR/training_by_<key>.png)"),
    ] = None,
    window: Annotated[int, typer.Option(help="moving-average window, episodes")] = 50,
    force: Annotated[bool, typer.Option("--force", help="overwrite --out")] = False,
    group_by: Annotated[
        str | None,
        typer.Option("--group-by", help="one mean curve ± band per value of this sweep axis, "
                     "run setting or config key (e.g. variant); runs may be sweep folders"),
    ] = None,
    band: Annotated[
        str, typer.Option(help="with --group-by: bootstrap (95 % interval of the mean) | minmax")
    ] = "bootstrap",
) -> None:
    """Plot reward, time, coverage and distance against episodes, one curve per run (or,
    with --group-by, mean ± band over the runs of each group against env steps)."""
    from pulslam.errors import ResultsError
    from pulslam.plots.training import Curve, plot_training
    from pulslam.training.checkpoints import EPISODES_FILE
    from pulslam.training.episodes import read_episodes

    if group_by is not None:
        from pulslam.commands.sweep import plot_groups

        plot_groups(runs, out, group_by, band, window, force)
        return
    if out is None:
        raise InvalidArgumentError("--out is required (the PNG to write)")
    if out.exists() and not force:
        raise ResultsError(f"--out {out}: exists; pass --force to overwrite")
    curves: list[Curve] = []
    for run in runs:
        csv_path = run / EPISODES_FILE if run.is_dir() else run
        rows = read_episodes(csv_path, strict=False)
        if not rows:
            raise InvalidArgumentError(f"{csv_path}: no finished episodes to plot")
        variant = rows[0].variant
        curves.append(Curve(label=f"{variant} (seed {rows[0].seed})", variant=variant,
                            rows=rows))
    plot_training(curves, out, window=window)
    Console().print(f"wrote {out}")


def register(app: typer.Typer) -> None:
    """Add ``pulslam train`` and ``pulslam plot-training`` to ``app``."""
    app.command("train")(train_command)
    app.command("plot-training")(plot_training_command)

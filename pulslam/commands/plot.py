"""``pulslam plot``: re-draw the figures of a results folder from its saved data, without
re-running anything.

* an ``evaluate`` / ``demo`` folder: per world, completeness against time and path length,
  D-optimality against time and the trajectory panels (from the episode traces);
* an ``explore`` folder (or one ``trace.npz``): its map and the same curves for one episode;
* a ``train`` run folder: the training curves (from its ``episodes.csv``).
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Annotated, Any

import typer

from pulslam.errors import InvalidArgumentError, ResultsError

EXPLORE_FIGURES = ("map", "completeness-time", "completeness-path", "dopt-time")
TRAIN_FIGURES = ("training",)


def folder_kind(results: Path) -> str:
    """``"evaluate"``, ``"explore"``, ``"trace"`` (one trace file) or ``"train"``.

    Raises:
        ResultsError: ``results`` is none of these, naming what was looked for.
    """
    if results.is_file() and results.suffix == ".npz":
        return "trace"
    if (results / "trace.npz").is_file():
        return "explore"
    episodes = results / "episodes.csv"
    if episodes.is_file():
        with episodes.open(encoding="utf-8", errors="replace", newline="") as handle:
            header = next(csv.reader(handle), [])
        if header[:1] == ["world"] and (results / "run.json").is_file():
            return "evaluate"
        if header[:1] == ["variant"]:
            return "train"
    raise ResultsError(
        f"{results}: not a results folder pulslam plot can read (an evaluate folder with "
        "run.json and episodes.csv, an explore folder with trace.npz, a training run folder "
        "with episodes.csv, or a trace .npz file)")


def plot_results(
    results: Path,
    out: Path | None = None,
    figures: tuple[str, ...] = (),
    fmt: str = "png",
    dpi: int = 150,
    methods: tuple[str, ...] = (),
    labels: dict[str, str] | None = None,
    worlds: tuple[str, ...] = (),
) -> list[Path]:
    """Re-draw the ``figures`` (default: all the folder has) of ``results`` into ``out``
    (default: the results folder itself); return the files written."""
    from pulslam.plots.style import check_dpi, check_format

    fmt, dpi = check_format(fmt, "--format"), check_dpi(dpi, "--dpi")
    kind = folder_kind(results)
    if kind == "evaluate":
        return _plot_evaluation(results, out or results, figures, fmt, dpi, methods, labels,
                                worlds)
    if kind == "train":
        _check_figures(figures, TRAIN_FIGURES)
        return [_plot_training(results, (out or results) / f"training.{fmt}", dpi)]
    trace_path = results if kind == "trace" else results / "trace.npz"
    return _plot_trace(trace_path, out or trace_path.parent, figures, fmt, dpi, labels)


def _check_figures(figures: tuple[str, ...], known: tuple[str, ...]) -> tuple[str, ...]:
    unknown = [f for f in figures if f not in known]
    if unknown:
        raise InvalidArgumentError(f"--figure {unknown[0]!r}: this folder has the figures "
                                   f"{', '.join(known)}")
    return figures or known


def _plot_evaluation(results: Path, out: Path, figures: tuple[str, ...], fmt: str, dpi: int,
                     methods: tuple[str, ...], labels: dict[str, str] | None,
                     worlds: tuple[str, ...]) -> list[Path]:
    import json

    from pulslam.evaluation.figures import FIGURES, draw_evaluation_figures
    from pulslam.evaluation.results import read_episodes

    figures = _check_figures(figures, FIGURES)
    try:
        run = json.loads((results / "run.json").read_text(encoding="utf-8"))
        all_worlds, all_methods = list(run["worlds"]), list(run["methods"])
    except (ValueError, KeyError, TypeError):
        raise ResultsError(f"{results / 'run.json'}: not an evaluation's run.json "
                           "(needs its worlds and methods)") from None
    rows = read_episodes(results / "episodes.csv")
    chosen_methods = _subset(methods, all_methods, "--methods", {r["method"] for r in rows})
    chosen_worlds = _subset(worlds, all_worlds, "--worlds", {r["world"] for r in rows})
    return draw_evaluation_figures(results, chosen_worlds, chosen_methods, rows,
                                   figure_dir=out, fmt=fmt, dpi=dpi, labels=labels,
                                   figures=figures)


def _subset(wanted: tuple[str, ...], known: list[str], flag: str, present: set[str]
            ) -> list[str]:
    if not wanted:
        return [k for k in known if k in present]
    unknown = [w for w in wanted if w not in present]
    if unknown:
        have = ", ".join(k for k in known if k in present) or "none"
        raise InvalidArgumentError(f"{flag}: {unknown[0]!r} has no episodes in this folder "
                                   f"(it has: {have})")
    return list(wanted)


def _plot_trace(path: Path, out: Path, figures: tuple[str, ...], fmt: str, dpi: int,
                labels: dict[str, str] | None) -> list[Path]:
    from pulslam.commands.explore import map_title
    from pulslam.plots.evaluation import plot_completeness, plot_dopt
    from pulslam.plots.maps import plot_trace_map
    from pulslam.trace import read_trace

    figures = _check_figures(figures, EXPLORE_FIGURES)
    trace = read_trace(path)
    method = str(trace.meta.get("method", "episode"))
    metrics = _explore_metrics(path.parent) if path.name == "trace.npz" else {}
    traces = {method: [trace]}
    stem = "" if path.name == "trace.npz" else f"{path.stem}_"
    written = []
    for name in figures:
        target = out / f"{stem}{name.replace('-', '_vs_', 1)}.{fmt}"
        what = f"{method} on {trace.meta.get('world', '?')} (seed {trace.meta.get('seed')})"
        if name == "map":
            blacklist = metrics.get("blacklisted_goals") or None
            plot_trace_map(trace, target, dpi=dpi, title=map_title(metrics) if metrics
                           else f"{what}: final map", goals=_points(blacklist))
        elif name == "dopt-time":
            plot_dopt(target, traces, f"{what}: pose uncertainty over time", labels, dpi)
        else:
            x = "time" if name == "completeness-time" else "path"
            plot_completeness(target, traces, x, f"{what}: map completeness", labels, dpi)
        written.append(target)
    return written


def _points(values: Any) -> Any:
    import numpy as np

    return None if not values else np.asarray(values, dtype=np.float64)


def _explore_metrics(folder: Path) -> dict[str, Any]:
    import json

    try:
        data = json.loads((folder / "metrics.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _plot_training(run_dir: Path, target: Path, dpi: int) -> Path:
    from pulslam.plots.training import Curve, plot_training
    from pulslam.training.episodes import read_episodes

    rows = read_episodes(run_dir / "episodes.csv", strict=False)
    if not rows:
        raise ResultsError(f"{run_dir / 'episodes.csv'}: no finished episodes to plot")
    curve = Curve(label=rows[0].variant, variant=rows[0].variant, rows=rows)
    # the window `pulslam train` draws training.png with
    plot_training([curve], target, window=min(50, max(1, len(rows) // 10)), dpi=dpi)
    return target


def _names(text: str | None) -> tuple[str, ...]:
    return tuple(n.strip() for n in (text or "").split(",") if n.strip())


def plot_command(
    results: Annotated[Path, typer.Argument(
        help="results folder (evaluate, demo, explore or train) or a trace .npz",
        show_default=False)],
    out: Annotated[Path | None, typer.Option(
        "--out", help="folder for the figures (default: the results folder)")] = None,
    figure: Annotated[list[str] | None, typer.Option(
        "--figure", help="completeness-time | completeness-path | dopt-time | trajectories "
        "(evaluate), map (explore), training (train); repeat for several; default: all")] = None,
    fmt: Annotated[str, typer.Option("--format", help="png | pdf | svg")] = "png",
    dpi: Annotated[int, typer.Option(help="resolution of PNG figures")] = 150,
    methods: Annotated[str | None, typer.Option(
        help="comma-separated methods to draw, in legend order (default: all)")] = None,
    labels: Annotated[str | None, typer.Option(
        help="method labels, e.g. pul=PUL-SLAM,frontier=Frontier")] = None,
    worlds: Annotated[str | None, typer.Option(
        help="comma-separated worlds to draw (evaluate folders; default: all)")] = None,
) -> None:
    """Re-draw the figures of RESULTS from its saved traces (nothing is re-run)."""
    from pulslam.plots.style import parse_labels

    try:
        names = parse_labels(labels)
    except InvalidArgumentError as err:
        raise InvalidArgumentError(f"--{err}") from None
    if not results.exists():
        raise ResultsError(f"{results}: no such folder or file")
    written = plot_results(results, out, tuple(figure or ()), fmt, dpi, _names(methods),
                           names, _names(worlds))
    for path in written:
        typer.echo(f"wrote {path}")


def register(app: typer.Typer) -> None:
    """Add ``pulslam plot`` to ``app``."""
    app.command("plot")(plot_command)

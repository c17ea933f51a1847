"""The figures of an evaluation folder, drawn from its saved episode traces only.

``pulslam evaluate`` (through :func:`pulslam.evaluation.report.write_report`) and
``pulslam plot`` both call :func:`draw_evaluation_figures`, so a re-drawn figure shows exactly
the data of the original. Per world (``<label>`` = the world's label):

* ``completeness_vs_time_<label>.<fmt>``, ``completeness_vs_path_<label>.<fmt>``;
* ``dopt_vs_time_<label>.<fmt>``;
* ``trajectories_<label>.<fmt>`` (each method's trial closest to its mean performance).

Each episode's trace is also written as CSV beside its ``.npz``
(``episodes/<label>/<method>/trial_<k>.csv``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pulslam.evaluation.report import representative_trial
from pulslam.evaluation.results import episode_file
from pulslam.evaluation.spec import world_labels
from pulslam.plots.style import check_dpi, check_format, method_label
from pulslam.trace import Trace, read_trace

FIGURES = ("completeness-time", "completeness-path", "dopt-time", "trajectories")
"""Figure names of an evaluation (``pulslam plot --figure``)."""


@dataclass(frozen=True)
class WorldTraces:
    """The traces of one world: per method its trials, and the representative trial."""

    world: str
    label: str
    traces: dict[str, list[Trace]]
    representative: dict[str, tuple[int, Trace]]


def load_world_traces(out: Path, worlds: Sequence[str], methods: Sequence[str],
                      rows: Sequence[Mapping[str, Any]]) -> list[WorldTraces]:
    """Read every episode trace of ``rows`` (an ``episodes.csv``) from the folder ``out``."""
    labels = world_labels(tuple(worlds))
    found = []
    for world in worlds:
        traces: dict[str, list[Trace]] = {}
        rep: dict[str, tuple[int, Trace]] = {}
        for method in methods:
            sel = sorted((r for r in rows if r["world"] == world and r["method"] == method),
                         key=lambda r: int(r["trial"]))
            if not sel:
                continue
            by_trial = {int(r["trial"]): read_trace(
                episode_file(out, labels[world], method, int(r["trial"]))) for r in sel}
            traces[method] = list(by_trial.values())
            best = int(representative_trial(sel)["trial"])
            rep[method] = (best, by_trial[best])
        if traces:
            found.append(WorldTraces(world, labels[world], traces, rep))
    return found


def draw_evaluation_figures(
    out: Path,
    worlds: Sequence[str],
    methods: Sequence[str],
    rows: Sequence[Mapping[str, Any]],
    figure_dir: Path | None = None,
    fmt: str = "png",
    dpi: int = 150,
    labels: Mapping[str, str] | None = None,
    figures: Sequence[str] = FIGURES,
) -> list[Path]:
    """Draw the ``figures`` of every world into ``figure_dir`` (default ``out``); return
    the files written. ``methods`` sets the legend order; ``labels`` renames methods."""
    from pulslam.plots.evaluation import plot_completeness, plot_dopt, plot_trajectories

    fmt, dpi = check_format(fmt), check_dpi(dpi)
    target = Path(out) if figure_dir is None else Path(figure_dir)
    written = []
    for wt in load_world_traces(Path(out), worlds, methods, rows):
        slug = wt.label
        n = max(len(v) for v in wt.traces.values())
        trials = f"mean ± std over {n} trial{'s' if n > 1 else ''}"
        for name in figures:
            path = target / f"{name.replace('-', '_vs_', 1)}_{slug}.{fmt}"
            if name == "completeness-time":
                plot_completeness(path, wt.traces, "time", f"{slug}: map completeness over "
                                  f"time ({trials})", labels, dpi)
            elif name == "completeness-path":
                plot_completeness(path, wt.traces, "path", f"{slug}: map completeness over "
                                  f"path length ({trials})", labels, dpi)
            elif name == "dopt-time":
                plot_dopt(path, wt.traces, f"{slug}: pose uncertainty over time (median, "
                          "25–75 %)", labels, dpi)
            else:
                panels = [(f"{method_label(m, labels)} (trial {k})", t)
                          for m, (k, t) in wt.representative.items()]
                plot_trajectories(path, panels, f"{slug}: final maps and paths (trial closest "
                                  "to each method's mean)", dpi)
            written.append(path)
    return written


def write_trace_csvs(out: Path, worlds: Sequence[str],
                     rows: Sequence[Mapping[str, Any]]) -> int:
    """Write each episode's trace CSV beside its ``.npz`` when missing or older; return how
    many were written."""
    from pulslam.atomic import write_text

    labels = world_labels(tuple(worlds))
    count = 0
    for r in rows:
        npz = episode_file(Path(out), labels[r["world"]], r["method"], int(r["trial"]))
        target = npz.with_suffix(".csv")
        if target.is_file() and target.stat().st_mtime >= npz.stat().st_mtime:
            continue
        write_text(target, read_trace(npz).to_csv())
        count += 1
    return count

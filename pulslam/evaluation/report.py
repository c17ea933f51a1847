"""Summaries of an evaluation: the paper's Table 2 (Markdown and CSV) and the figures.

Times, path lengths and completeness are summarised as mean ± population std over trials;
the best value per world is bold (time and path only among methods without collisions). The
paper's published numbers are shown beside ours for reference only.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pulslam.atomic import write_text
from pulslam.errors import InvalidArgumentError
from pulslam.evaluation.spec import METHOD_LABELS, EvalSpec, world_labels, world_slug

PAPER_TABLE2: dict[str, dict[str, tuple[float, float, float]]] = {
    "env2": {
        "frontier": (322.14, 50.19, 99.30),
        "rrt": (553.68, 58.40, 99.24),
        "dasl": (288.84, 51.88, 100.0),
        "pul": (235.23, 41.84, 98.56),
    },
    "env3": {
        "frontier": (334.98, 34.10, 99.68),
        "rrt": (268.89, 37.29, 98.45),
        "dasl": (199.59, 36.12, 89.23),
        "pul": (167.07, 29.26, 94.13),
    },
    "env4": {
        "frontier": (778.67, 60.32, 99.55),
        "rrt": (698.30, 90.15, 99.85),
        "dasl": (383.13, 69.32, 98.46),
        "pul": (272.06, 52.26, 99.93),
    },
}
"""The paper's published Table 2 (time s, path m, completeness %) in *its* Gazebo worlds.

Shown beside our numbers for reference only: our env2–env4 are re-creations, not the same
worlds, so the values are not directly comparable.
"""

@dataclass(frozen=True)
class Summary:
    """Mean and standard deviation of one world × method over its trials."""

    world: str
    method: str
    n: int
    time_mean: float
    time_std: float
    path_mean: float
    path_std: float
    completeness_mean: float
    completeness_std: float
    collisions: int
    finished: int


def summarise(rows: Sequence[dict[str, Any]], spec: EvalSpec) -> list[Summary]:
    """One :class:`Summary` per world × method present in ``rows`` (table order).

    ``finished`` counts the episodes a method ended by itself (not timeout/collision).
    Standard deviations are population std over trials (0 for one trial).
    """
    out = []
    for world in spec.worlds:
        for method in spec.methods:
            sel = [r for r in rows if r["world"] == world and r["method"] == method]
            if not sel:
                continue
            t = np.array([r["time_s"] for r in sel])
            p = np.array([r["path_m"] for r in sel])
            c = np.array([r["completeness"] for r in sel]) * 100.0
            out.append(
                Summary(
                    world=world,
                    method=method,
                    n=len(sel),
                    time_mean=float(t.mean()),
                    time_std=float(t.std()),
                    path_mean=float(p.mean()),
                    path_std=float(p.std()),
                    completeness_mean=float(c.mean()),
                    completeness_std=float(c.std()),
                    collisions=int(sum(r["collisions"] > 0 for r in sel)),
                    finished=int(
                        sum(r["termination_reason"] not in ("timeout", "collision") for r in sel)
                    ),
                )
            )
    return out


REFERENCE_METHOD = "oracle"
"""The method the efficiency columns divide by: the true-map lower bound
(:mod:`pulslam.explore.oracle`)."""


def efficiency(
    summaries: Sequence[Summary], reference: str = REFERENCE_METHOD
) -> dict[tuple[str, str], tuple[float, float]]:
    """Each method's mean time and path as multiples of ``reference``'s in the same world.

    Returns ``(world, method) → (time_mean / ref time_mean, path_mean / ref path_mean)`` for
    the worlds where ``reference`` ran (its own row is ``(1, 1)``; ``nan`` where the reference
    mean is 0); empty when it ran nowhere. A ratio below 1 means the method stopped sooner or
    drove less than the lower bound, which it can only do by mapping less (see completeness).
    """
    refs = {s.world: s for s in summaries if s.method == reference}
    out: dict[tuple[str, str], tuple[float, float]] = {}
    for s in summaries:
        ref = refs.get(s.world)
        if ref is None:
            continue
        out[(s.world, s.method)] = (_ratio(s.time_mean, ref.time_mean),
                                    _ratio(s.path_mean, ref.path_mean))
    return out


def _ratio(value: float, reference: float) -> float:
    return value / reference if reference > 0 else float("nan")


def representative_trial(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The trial closest to the mean performance.

    Distance = Euclidean distance of (time, path length, completeness) from their means, each
    divided by its standard deviation over the trials (metrics with zero spread are left
    out); ties go to the lowest trial index.
    """
    if not rows:
        raise InvalidArgumentError("representative_trial needs at least one row")
    keys = ("time_s", "path_m", "completeness")
    values = np.array([[float(r[k]) for k in keys] for r in rows])
    mean, std = values.mean(axis=0), values.std(axis=0)
    use = std > 0
    if not use.any():
        return min(rows, key=lambda r: int(r["trial"]))
    z = (values[:, use] - mean[use]) / std[use]
    dist = np.sqrt((z**2).sum(axis=1))
    best = min(range(len(rows)), key=lambda i: (round(float(dist[i]), 12), int(rows[i]["trial"])))
    return rows[best]


def write_report(out: Path, spec: EvalSpec, rows: Sequence[dict[str, Any]]) -> None:
    """Write ``table.md``, ``table.csv`` and the figures for ``rows``."""
    summaries = summarise(rows, spec)
    write_text(out / "table.md", format_table_md(summaries, spec))
    write_text(out / "table.csv", format_table_csv(summaries))
    from pulslam.evaluation.figures import draw_evaluation_figures, write_trace_csvs

    write_trace_csvs(out, spec.worlds, rows)
    draw_evaluation_figures(out, spec.worlds, spec.methods, rows)


def _best(summaries: Sequence[Summary], world: str) -> dict[str, str]:
    """The method with the best mean of each column in ``world``.

    Time and path length are only compared among methods that never collided in that world:
    an episode cut short by a crash is fast and short, not good. Completeness compares all.
    The reference (:data:`REFERENCE_METHOD`) is a bound, not a contender: never bold.
    """
    sel = [s for s in summaries if s.world == world and s.method != REFERENCE_METHOD]
    best: dict[str, str] = {}
    safe = [s for s in sel if s.collisions == 0]
    if safe:
        best["time"] = min(safe, key=lambda s: s.time_mean).method
        best["path"] = min(safe, key=lambda s: s.path_mean).method
    if sel:
        best["completeness"] = max(sel, key=lambda s: s.completeness_mean).method
    return best


def format_table_md(summaries: Sequence[Summary], spec: EvalSpec) -> str:
    """The paper's Table 2 layout in Markdown, best value per world in bold.

    The paper's own numbers (its Gazebo worlds) are alongside, labelled as such.
    """
    ratios = efficiency(summaries)
    ref_label = METHOD_LABELS.get(REFERENCE_METHOD, REFERENCE_METHOD)
    lines = [
        f"Evaluation: {spec.trials} trial(s) per world × method, backend `{spec.backend}`, "
        f"time cap {spec.max_time:g} s, seed {spec.seed}. Mean ± std over trials; best in bold "
        "(time and path only among methods without collisions).",
        "Paper columns: the published Table 2 values in the paper's own Gazebo worlds, for "
        "reference only (not the same worlds).",
        "",
        "| Env | Method | Time (s) | Path length (m) | Map completeness (%) | finished "
        "| collisions | paper time (s) | paper path (m) | paper completeness (%) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    if ratios:
        lines[1:1] = [f"Time and path ÷ {ref_label}: the mean as a multiple of the true-map "
                      "lower bound's in that world."]
        lines[-2] += " time ÷ oracle | path ÷ oracle |"
        lines[-1] += "---|---|"
    labels = world_labels(spec.worlds)
    for world in spec.worlds:
        best = _best(summaries, world)
        for s in (x for x in summaries if x.world == world):
            paper = PAPER_TABLE2.get(world_slug(world), {}).get(s.method)
            pcols = [f"{v:.2f}" for v in paper] if paper else ["–", "–", "–"]
            cells = [
                labels[world],
                METHOD_LABELS.get(s.method, s.method),
                _cell(s.time_mean, s.time_std, best.get("time") == s.method),
                _cell(s.path_mean, s.path_std, best.get("path") == s.method),
                _cell(s.completeness_mean, s.completeness_std,
                      best.get("completeness") == s.method),
                f"{s.finished}/{s.n}",
                f"{s.collisions}/{s.n}",
                *pcols,
            ]
            if ratios:
                cells += [_times(r) for r in ratios.get((world, s.method), (None, None))]
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _times(ratio: float | None) -> str:
    return "–" if ratio is None or math.isnan(ratio) else f"{ratio:.2f}×"


def _cell(mean: float, std: float, bold: bool) -> str:
    text = f"{mean:.2f} ± {std:.2f}"
    return f"**{text}**" if bold else text


TABLE_FORMATS = ("text", "markdown", "csv", "json")
"""What :func:`format_table` writes: an aligned terminal table (80 columns), the Markdown
Table 2, CSV, or JSON."""


def format_table(summaries: Sequence[Summary], spec: EvalSpec, table_format: str) -> str:
    """The summaries in ``table_format`` (one of :data:`TABLE_FORMATS`)."""
    if table_format == "text":
        return format_table_text(summaries, spec)
    if table_format == "markdown":
        return format_table_md(summaries, spec)
    if table_format == "csv":
        return format_table_csv(summaries)
    if table_format == "json":
        return format_table_json(summaries)
    raise InvalidArgumentError(f"table_format: {table_format!r}; use one of "
                               f"{', '.join(TABLE_FORMATS)}")


TEXT_HEADERS = ("method", "time s", "path m", "compl. %", "done", "coll.")


def format_table_text(summaries: Sequence[Summary], spec: EvalSpec) -> str:
    """A plain aligned table for an 80-column terminal: one block per world (its label on a
    line of its own), a row per method with compact mean ± std (:func:`_compact`; percentages
    with one decimal), ``*`` on the best value
    (time and path only among methods without collisions), ``done`` = ended by itself."""
    labels = world_labels(spec.worlds)
    blocks: list[tuple[str, list[list[str]]]] = []
    for world in spec.worlds:
        best = _best(summaries, world)
        rows = [[s.method,
                 _compact_cell(s.time_mean, s.time_std, best.get("time") == s.method),
                 _compact_cell(s.path_mean, s.path_std, best.get("path") == s.method),
                 _compact_cell(s.completeness_mean, s.completeness_std,
                               best.get("completeness") == s.method, percent=True),
                 f"{s.finished}/{s.n}", f"{s.collisions}/{s.n}"]
                for s in summaries if s.world == world]
        if rows:
            blocks.append((labels[world], rows))
    cells = [list(TEXT_HEADERS)] + [r for _, rows in blocks for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(TEXT_HEADERS))]

    def line(row: Sequence[str]) -> str:
        first = f"  {row[0]:<{widths[0]}}"
        rest = [f"{c:>{w}}" for c, w in zip(row[1:], widths[1:], strict=True)]
        return "  ".join([first, *rest]).rstrip()

    trials = f"{spec.trials} trial{'s' if spec.trials != 1 else ''}"
    out = [f"{trials}, backend {spec.backend}, cap {spec.max_time:g} s, seeds "
           f"{spec.seed}..{spec.seed + spec.trials - 1}; mean ± std, * best",
           line(TEXT_HEADERS)]
    for label, rows in blocks:
        out.append(label)
        out.extend(line(r) for r in rows)
    return "\n".join(out) + "\n"


def _compact(value: float) -> str:
    """A number in at most 4 significant digits' room: 1234, 123, 12.3, 1.23."""
    magnitude = abs(value)
    if not np.isfinite(value) or magnitude >= 100:
        return f"{value:.0f}"
    return f"{value:.1f}" if magnitude >= 10 else f"{value:.2f}"


def _compact_cell(mean: float, std: float, best: bool, percent: bool = False) -> str:
    """``mean ± std`` compactly (a percentage always with one decimal), ``*`` if best."""
    text = f"{mean:.1f} ± {std:.1f}" if percent else f"{_compact(mean)} ± {_compact(std)}"
    return f"{text}{'*' if best else ' '}"


def format_table_json(summaries: Sequence[Summary]) -> str:
    """The summaries as a JSON list of objects (the :class:`Summary` fields and the paper's
    values, ``null`` where the paper has none)."""
    items = []
    for s in summaries:
        paper = PAPER_TABLE2.get(world_slug(s.world), {}).get(s.method)
        items.append({**asdict(s), "paper_time": paper[0] if paper else None,
                      "paper_path": paper[1] if paper else None,
                      "paper_completeness": paper[2] if paper else None})
    return json.dumps(items, indent=2) + "\n"


def format_table_csv(summaries: Sequence[Summary]) -> str:
    """The summaries as CSV (one row per world × method), with the paper's values."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    ratios = efficiency(summaries)
    writer.writerow(
        [
            "world", "method", "n", "time_mean", "time_std", "path_mean", "path_std",
            "completeness_mean", "completeness_std", "finished", "collisions",
            "paper_time", "paper_path", "paper_completeness",
        ] + (["time_vs_oracle", "path_vs_oracle"] if ratios else [])
    )
    for s in summaries:
        paper = PAPER_TABLE2.get(world_slug(s.world), {}).get(s.method, ("", "", ""))
        extra = ([f"{r:.6g}" for r in ratios[(s.world, s.method)]]
                 if (s.world, s.method) in ratios else ["", ""]) if ratios else []
        writer.writerow(
            [
                s.world, s.method, s.n, f"{s.time_mean:.6g}", f"{s.time_std:.6g}",
                f"{s.path_mean:.6g}", f"{s.path_std:.6g}", f"{s.completeness_mean:.6g}",
                f"{s.completeness_std:.6g}", s.finished, s.collisions, *paper, *extra,
            ]
        )
    return buffer.getvalue()

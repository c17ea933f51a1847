"""The sweep's own files: ``sweep.json`` (spec, digest, every cell's state) and
``summary.csv`` (one row per cell).

``sweep.json`` is written only by the sweep process, atomically, after every change::

    format          1
    spec_digest     SHA-256 of the spec (see :mod:`pulslam.sweep.spec`)
    spec            the validated spec (fixed settings, axes, config file digests)
    spec_file       the spec file it was last run with
    axes            axis names in order
    order           cell names in grid order (``cells`` is stored with sorted keys)
    cells           {name: {axes, settings, status, error, attempts: [...]}}
    created, updated, git_revision

A cell's ``status`` is ``pending``, ``running``, ``finished``, ``interrupted`` or ``failed``;
each attempt (one call of :func:`~pulslam.sweep.cell.run_cell`) records its start, mode
(new / resume / restart), outcome, timesteps, seconds and host.

``summary.csv`` columns: ``cell``, the axes (override axes by their config key), ``status``,
``timesteps`` (of the final model, or of the newest checkpoint), ``episodes``, the last
(``final_*``) and the best (``best_*``, as training ranks them: fewer collisions, then higher
mean completeness) greedy evaluation — ``timestep``, ``mean_completeness``,
``min_completeness``, ``collisions``, ``mean_steps`` — then ``wall_seconds`` (all attempts,
process start to end), ``train_seconds`` (PPO ``learn``, with the evaluations and checkpoints
taken during it), ``steps_per_second`` (steps trained over ``train_seconds``) and ``error``.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

from pulslam.atomic import write_json, write_text
from pulslam.errors import ResultsError
from pulslam.sweep.cell import FINISHED_FILE, LATEST_CHECKPOINT, CellOutcome
from pulslam.sweep.spec import Cell, SweepSpec, format_value

SWEEP_FILE = "sweep.json"
SUMMARY_FILE = "summary.csv"
LOG_DIR = "logs"
FORMAT = 1

EVAL_FIELDS: tuple[str, ...] = (
    "timestep", "mean_completeness", "min_completeness", "collisions", "mean_steps",
)


def read_sweep(out: Path) -> dict[str, Any]:
    """``out/sweep.json`` as a dict; :class:`ResultsError` naming the file if it is broken."""
    path = out / SWEEP_FILE
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ResultsError(f"{path}: not found; {out} is not a sweep folder") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ResultsError(f"{path}: not valid JSON ({err})") from None
    if not isinstance(data, dict) or not isinstance(data.get("cells"), dict):
        raise ResultsError(f"{path}: lacks the 'cells' mapping of a sweep record")
    return data


def new_record(spec: SweepSpec, cells: list[Cell], spec_file: str, created: str,
               revision: str, old: dict[str, Any] | None) -> dict[str, Any]:
    """A ``sweep.json`` for ``cells``; a cell the ``old`` record holds with the same settings
    keeps its status and attempts."""
    old_cells = (old or {}).get("cells", {})
    entries: dict[str, Any] = {}
    for cell in cells:
        settings = cell.settings.as_json()
        previous = old_cells.get(cell.name)
        if previous is not None and previous.get("settings") == settings:
            entry = dict(previous)
        else:
            entry = {"status": "pending", "error": "", "attempts": []}
        entry.update(axes=cell.axes, settings=settings)
        entries[cell.name] = entry
    return {
        "format": FORMAT,
        "spec_digest": spec.digest,
        "spec": spec.canonical(),
        "spec_file": spec_file,
        "axes": spec.axis_names,
        "order": [cell.name for cell in cells],
        "cells": entries,
        "created": (old or {}).get("created", created),
        "updated": created,
        "git_revision": revision,
    }


def save_record(out: Path, record: dict[str, Any]) -> None:
    """Write ``out/sweep.json`` atomically."""
    write_json(out / SWEEP_FILE, record)


def record_start(record: dict[str, Any], name: str, when: str) -> None:
    """Mark cell ``name`` running from ``when``."""
    entry = record["cells"][name]
    entry["status"] = "running"
    entry["attempts"].append({"started": when, "status": "running"})


def record_outcome(record: dict[str, Any], outcome: CellOutcome, when: str) -> None:
    """Store ``outcome`` in its cell's newest attempt and status."""
    entry = record["cells"][outcome.name]
    attempt = dict(asdict(outcome), ended=when)
    attempt.pop("name")
    attempt.pop("traceback")
    if entry["attempts"] and entry["attempts"][-1].get("status") == "running":
        attempt["started"] = entry["attempts"][-1].get("started")
        entry["attempts"][-1] = attempt
    else:
        entry["attempts"].append(attempt)
    entry["status"] = "finished" if outcome.status in ("finished", "skipped") else outcome.status
    entry["error"] = outcome.error
    record["updated"] = when


def write_log(out: Path, outcome: CellOutcome) -> Path | None:
    """``out/logs/<cell>.log``: the traceback of a failed cell (None if there is none)."""
    if not outcome.traceback:
        return None
    path = out / LOG_DIR / f"{outcome.name}.log"
    write_text(path, f"{outcome.error}\n\n{outcome.traceback}")
    return path


# ---------------------------------------------------------------------------------- summary
def _axis_column(name: str) -> str:
    return name[len("set."):] if name.startswith("set.") else name


def _cell_value(value: Any) -> str:
    return value if isinstance(value, str) else format_value(value)


def _timesteps(run_dir: Path) -> int | None:
    for path in (run_dir / FINISHED_FILE, run_dir / LATEST_CHECKPOINT):
        if path.is_file():
            try:
                return int(json.loads(path.read_text(encoding="utf-8"))["timestep"])
            except (ValueError, KeyError, TypeError, UnicodeDecodeError):
                return None
    return None


def cell_order(record: dict[str, Any]) -> list[str]:
    """The record's cell names in grid order."""
    order = [n for n in record.get("order", []) if n in record["cells"]]
    return order + [n for n in record["cells"] if n not in order]


def summary_rows(out: Path, record: dict[str, Any]) -> list[dict[str, Any]]:
    """One dict per cell in grid order (the columns of ``summary.csv``)."""
    from pulslam.training.episodes import read_episodes
    from pulslam.training.evaluation import EvaluationRow, read_evaluations

    rows = []
    for name in cell_order(record):
        entry = record["cells"][name]
        run_dir = out / name
        row: dict[str, Any] = {"cell": name}
        for axis in record.get("axes", []):
            row[_axis_column(axis)] = _cell_value(entry["axes"].get(axis))
        row["status"] = entry.get("status", "")
        row["timesteps"] = _timesteps(run_dir)
        episodes_csv = run_dir / "episodes.csv"
        row["episodes"] = (len(read_episodes(episodes_csv, strict=False))
                           if episodes_csv.is_file() else 0)
        evaluations = read_evaluations(run_dir) if run_dir.is_dir() else []
        final = evaluations[-1] if evaluations else None
        best = max(evaluations, key=EvaluationRow.score) if evaluations else None
        for prefix, ev in (("final", final), ("best", best)):
            for key in EVAL_FIELDS:
                row[f"{prefix}_{key}"] = getattr(ev, key) if ev is not None else None
        attempts = [a for a in entry.get("attempts", []) if a.get("status") != "running"]
        wall = sum(float(a.get("wall_seconds", 0.0)) for a in attempts)
        learn = sum(float(a.get("train_seconds", 0.0)) for a in attempts)
        trained = sum(max(0, int(a.get("timesteps", 0)) - int(a.get("start_timestep", 0)))
                      for a in attempts if a.get("status") in ("finished", "interrupted"))
        row["wall_seconds"] = round(wall, 3)
        row["train_seconds"] = round(learn, 3)
        row["steps_per_second"] = round(trained / learn, 2) if learn > 0 else None
        row["error"] = entry.get("error", "")
        rows.append(row)
    return rows


def write_summary(out: Path, record: dict[str, Any]) -> list[dict[str, Any]]:
    """Write ``out/summary.csv`` atomically; return its rows."""
    rows = summary_rows(out, record)
    buffer = io.StringIO()
    if rows:
        writer = csv.DictWriter(buffer, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: "" if v is None else v for k, v in row.items()})
    write_text(out / SUMMARY_FILE, buffer.getvalue())
    return rows

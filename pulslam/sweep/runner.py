"""Run a sweep: validate the spec, record it, train every unfinished cell, summarise.

:func:`run_sweep` refuses a spec that does not validate before anything is written or
started. The folder ``out`` holds ``sweep.json`` (:mod:`pulslam.sweep.record`), one run folder
per cell (``out/<cell>/``, exactly what ``pulslam train --out out/<cell>`` writes, so
``pulslam train --out out/<cell> --resume`` and every tool reading run folders work on it),
``summary.csv``, and ``logs/<cell>.log`` for cells that failed.

Running the same spec again skips finished cells, resumes cells that have a checkpoint and
retries failed ones. A different spec (another digest) is refused unless ``force``: then cells
whose settings changed are removed and trained afresh, unchanged ones are kept.
"""

from __future__ import annotations

import os
import shutil
import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pulslam.errors import ConfigError, InvalidArgumentError, PulslamError, ResultsError
from pulslam.ray_session import import_ray
from pulslam.sweep.cell import CellOutcome, CellTask, cell_mode, check_preset_support
from pulslam.sweep.executors import EXECUTORS, StopRequest, execute
from pulslam.sweep.record import (
    SWEEP_FILE,
    new_record,
    read_sweep,
    record_outcome,
    record_start,
    save_record,
    write_log,
    write_summary,
)
from pulslam.sweep.spec import Cell, SweepSpec, load_spec

Event = Callable[[str, dict[str, Any]], None]
"""Progress callback: ``(kind, data)`` with kind ``start``, ``done`` or ``skip``."""


@dataclass(frozen=True)
class SweepResult:
    """What :func:`run_sweep` did.

    Attributes:
        out: the sweep folder.
        statuses: ``{cell: status}`` after this call (``finished``, ``failed``,
            ``interrupted``, ``pending``).
        ran: cells trained (or resumed) by this call, in completion order.
        skipped: cells that had finished before this call.
        rows: the rows of ``summary.csv``.
        interrupted: the sweep was stopped by a signal.
    """

    out: Path
    statuses: dict[str, str]
    ran: list[str]
    skipped: list[str]
    rows: list[dict[str, Any]]
    interrupted: bool

    @property
    def failed(self) -> list[str]:
        """Cells whose last attempt failed."""
        return [name for name, status in self.statuses.items() if status == "failed"]


def validate_cells(spec: SweepSpec, cells: list[Cell]) -> None:
    """Build every variant cell's config (unknown override keys and wrong value types are
    found here, before anything runs); check that presets are supported when used."""
    from pulslam.training.variants import variant_config

    if any(cell.settings.preset is not None for cell in cells):
        check_preset_support()
    for cell in cells:
        s = cell.settings
        if s.variant is None:
            continue
        try:
            variant_config(s.variant, s.config, s.overrides)
        except PulslamError as err:
            raise ConfigError(f"{spec.source}: cell {cell.name}: {err}") from None


def _now() -> str:
    from pulslam.training.checkpoints import now_utc

    return now_utc()


def _open_folder(out: Path, spec: SweepSpec, cells: list[Cell], spec_file: str,
                 force: bool) -> dict[str, Any]:
    """Check ``out`` against the spec; return the record to run with (not yet written)."""
    from pulslam.training.checkpoints import git_revision

    if out.exists() and not out.is_dir():
        raise ResultsError(f"--out {out}: exists and is not a folder")
    old: dict[str, Any] | None = None
    if (out / SWEEP_FILE).is_file():
        old = read_sweep(out)
        if old.get("spec_digest") != spec.digest and not force:
            raise ResultsError(
                f"--out {out}: holds a sweep of a different spec ({old.get('spec_file')}, "
                f"digest {str(old.get('spec_digest'))[:12]}, this one {spec.digest[:12]}); "
                "use another folder, or pass --force to adopt this spec (cells whose settings "
                "changed are trained afresh)")
    elif out.is_dir() and any(out.iterdir()) and not force:
        raise ResultsError(f"--out {out}: is not empty and holds no {SWEEP_FILE}; use an empty "
                           "or new folder (or --force)")
    record = new_record(spec, cells, spec_file, _now(), git_revision(), old)
    if old is not None:
        for name, entry in old.get("cells", {}).items():
            changed = name in record["cells"] and entry.get("settings") != record["cells"][
                name]["settings"]
            if changed and (out / name).is_dir():
                shutil.rmtree(out / name)
    return record


@contextmanager
def _stop_on_signals(stop: StopRequest) -> Iterator[None]:
    """SIGINT / SIGTERM: the first asks the cells to checkpoint and stop, a second one kills."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        if stop.requested:
            stop.hard = True
        stop.requested = True

    previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)


def run_sweep(
    spec: str | os.PathLike[str] | SweepSpec,
    out: str | os.PathLike[str],
    *,
    executor: str = "local",
    address: str | None = None,
    max_parallel: int | None = None,
    force: bool = False,
    fixed: list[str] | tuple[str, ...] = (),
    on_event: Event | None = None,
) -> SweepResult:
    """Train every cell of ``spec`` into ``out/<cell>/`` and write ``summary.csv``.

    Args:
        spec: a spec file (see :mod:`pulslam.sweep.spec`) or a parsed :class:`SweepSpec`.
        out: the sweep folder (created).
        executor: ``local`` (processes on this machine) or ``ray`` (optional extra).
        address: Ray cluster address (``ray`` only; default: a local Ray instance).
        max_parallel: cells at once (default: the CPUs of this machine, or of the Ray cluster,
            // the largest ``n_envs``).
        force: adopt a spec different from the one ``out`` was run with.
        fixed: ``key=value`` items set in the spec's ``fixed`` section before it is validated
            (:func:`pulslam.sweep.spec.apply_fixed`; part of the digest).
        on_event: progress callback (see :data:`Event`).

    Raises:
        ConfigError: the spec does not validate (nothing is written or started).
        InvalidArgumentError: unknown executor, bad ``max_parallel``, ray not installed.
        ResultsError: ``out`` holds another spec's sweep (without ``force``) or other files.
    """
    if isinstance(spec, SweepSpec):
        if fixed:
            raise InvalidArgumentError("fixed applies to a spec file, not a parsed SweepSpec")
        parsed = spec
    else:
        parsed = load_spec(spec, fixed)
    spec_file = parsed.source
    cells = parsed.cells()
    validate_cells(parsed, cells)
    if executor not in EXECUTORS:
        raise InvalidArgumentError(f"executor {executor!r}: use one of {', '.join(EXECUTORS)}")
    if executor == "ray":
        import_ray()
    folder = Path(out).resolve()
    record = _open_folder(folder, parsed, cells, spec_file, force)
    folder.mkdir(parents=True, exist_ok=True)

    tasks: list[CellTask] = []
    skipped: list[str] = []
    for cell in cells:
        entry = record["cells"][cell.name]
        if cell_mode(folder / cell.name) == "skip":
            entry["status"] = "finished"
            skipped.append(cell.name)
            if on_event:
                on_event("skip", {"cell": cell.name})
            continue
        if entry["status"] in ("finished", "running"):
            entry["status"] = "pending"  # its folder says otherwise (removed or killed)
        tasks.append(CellTask(name=cell.name, out=str(folder / cell.name),
                              settings=cell.settings))
    save_record(folder, record)
    write_summary(folder, record)

    ran: list[str] = []

    def started(task: CellTask) -> None:
        record_start(record, task.name, _now())
        save_record(folder, record)
        if on_event:
            on_event("start", {"cell": task.name})

    def finished(outcome: CellOutcome) -> None:
        record_outcome(record, outcome, _now())
        save_record(folder, record)
        write_log(folder, outcome)
        write_summary(folder, record)
        if outcome.status != "skipped":
            ran.append(outcome.name)
        if on_event:
            on_event("done", {"cell": outcome.name, "status": outcome.status,
                              "error": outcome.error, "wall_seconds": outcome.wall_seconds})

    stop = StopRequest()
    with _stop_on_signals(stop):
        execute(tasks, executor, max_parallel=max_parallel, address=address, stop=stop,
                on_start=started, on_done=finished)
    for entry in record["cells"].values():
        if entry["status"] == "running":  # never reported back (the sweep itself failed)
            entry["status"] = "interrupted"
    save_record(folder, record)
    rows = write_summary(folder, record)
    return SweepResult(
        out=folder,
        statuses={name: e["status"] for name, e in record["cells"].items()},
        ran=ran, skipped=skipped, rows=rows, interrupted=stop.requested,
    )

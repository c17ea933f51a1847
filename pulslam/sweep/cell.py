"""One sweep cell: an ordinary training run folder, trained or resumed by :func:`run_cell`.

:func:`run_cell` is what an executor runs in a worker (a local process or a Ray task); it
takes a picklable :class:`CellTask` and returns a picklable :class:`CellOutcome`, and never
raises for a training failure: the error is returned, so one failed cell does not stop the
others. It looks at the folder itself, so a retried task (Ray re-runs a task whose worker
died) continues where the folder stands:

* ``model.json`` present: the run finished; nothing is trained (``skipped``).
* a checkpoint present: ``train(..., resume=True)`` from the newest one.
* ``run.json`` without a checkpoint (killed in the first minutes): trained again from the
  start (``force=True`` replaces only that run's files).
* otherwise: a new run.
"""

from __future__ import annotations

import inspect
import socket
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pulslam.errors import InvalidArgumentError
from pulslam.sweep.spec import CellSettings

FINISHED_FILE = "model.json"
"""A run folder holding this file finished training (written last, atomically, by train)."""

RUN_FILE = "run.json"
LATEST_CHECKPOINT = Path("checkpoints") / "latest.json"


@dataclass(frozen=True)
class CellTask:
    """One cell to train: its name, run folder (absolute path) and settings."""

    name: str
    out: str
    settings: CellSettings


@dataclass(frozen=True)
class CellOutcome:
    """What :func:`run_cell` did.

    Attributes:
        status: ``finished`` (trained to the end now), ``skipped`` (had finished before),
            ``interrupted`` (stopped by a signal; a checkpoint was written) or ``failed``.
        error: one line ``"<ErrorType>: <message>"`` when failed, else ``""``.
        mode: ``new``, ``resume``, ``restart`` or ``skip``: how the folder was found.
        start_timestep, timesteps: ``num_timesteps`` at the start and end of this call.
        train_seconds: wall seconds of PPO's ``learn`` in this call (as ``train`` reports).
        wall_seconds: wall seconds of the whole call (env building, evaluation, saving).
        host: the node that ran it.
        traceback: the Python traceback of a failure (for the sweep's log), else ``""``.
    """

    name: str
    status: str
    error: str
    mode: str
    start_timestep: int
    timesteps: int
    train_seconds: float
    wall_seconds: float
    host: str
    traceback: str = ""


def cell_mode(run_dir: Path) -> str:
    """How :func:`run_cell` treats ``run_dir``: ``skip``, ``resume``, ``restart`` or ``new``."""
    if (run_dir / FINISHED_FILE).is_file():
        return "skip"
    if (run_dir / LATEST_CHECKPOINT).is_file():
        return "resume"
    if (run_dir / RUN_FILE).is_file():
        return "restart"
    return "new"


def train_arguments(settings: CellSettings) -> dict[str, Any]:
    """Keyword arguments of :func:`pulslam.train.train` for ``settings`` (``preset`` only when
    set, so a pulslam whose ``train`` has no presets still runs variant cells)."""
    kwargs: dict[str, Any] = {
        "variant": settings.variant, "world": settings.world, "backend": settings.backend,
        "timesteps": settings.timesteps, "seed": settings.seed, "n_envs": settings.n_envs,
        "config_path": settings.config, "overrides": tuple(settings.overrides),
    }
    if settings.preset is not None:
        kwargs["preset"] = settings.preset
    return kwargs


def check_preset_support() -> None:
    """Raise :class:`InvalidArgumentError` when this pulslam's ``train`` takes no ``preset``."""
    from pulslam.train import train

    if "preset" not in inspect.signature(train).parameters:
        raise InvalidArgumentError(
            "preset: this pulslam's train() has no presets; give each cell a variant instead")


def _one_line(err: BaseException) -> str:
    text = str(err).strip().splitlines()
    return f"{type(err).__name__}: {text[0] if text else ''}".rstrip(": ")


def run_cell(task: CellTask) -> CellOutcome:
    """Train (or resume, or skip) one cell; never raises for a failed run (see module notes).

    The run folder is whatever ``pulslam train --out <folder>`` with the same settings writes,
    and ``pulslam train --out <folder> --resume`` continues it.
    """
    from pulslam.train import train

    began = time.perf_counter()
    run_dir = Path(task.out)
    mode = cell_mode(run_dir)
    host = socket.gethostname()

    def outcome(status: str, error: str = "", start: int = 0, steps: int = 0,
                seconds: float = 0.0, trace: str = "") -> CellOutcome:
        return CellOutcome(name=task.name, status=status, error=error, mode=mode,
                           start_timestep=start, timesteps=steps, train_seconds=seconds,
                           wall_seconds=time.perf_counter() - began, host=host, traceback=trace)

    if mode == "skip":
        return outcome("skipped")
    if not run_dir.parent.is_dir():
        return outcome("failed", f"ResultsError: the sweep folder {run_dir.parent} is not "
                       f"visible on {host}; put the sweep's --out on a filesystem every node "
                       "mounts at the same path")
    kwargs = train_arguments(task.settings)
    try:
        if mode == "resume":
            # the run keeps its own settings; only the budget may be given again
            result = train(run_dir, resume=True, timesteps=task.settings.timesteps,
                           progress_bar=False)
        else:
            result = train(run_dir, force=mode == "restart", progress_bar=False, **kwargs)
    except KeyboardInterrupt:
        return outcome("interrupted", "KeyboardInterrupt: stopped before a checkpoint")
    except Exception as err:  # any failure of one run is recorded, not raised
        return outcome("failed", _one_line(err), trace=traceback.format_exc())
    _plot_run(run_dir)
    status = "interrupted" if result.interrupted else "finished"
    return outcome(status, start=result.start_timestep, steps=result.timesteps,
                   seconds=result.elapsed)


def _plot_run(run_dir: Path) -> None:
    """``run_dir/training.png``, as ``pulslam train`` draws it after training."""
    from pulslam.plots.training import Curve, plot_training
    from pulslam.training.episodes import read_episodes

    rows = read_episodes(run_dir / "episodes.csv", strict=False)
    if rows:
        curve = Curve(label=rows[0].variant, variant=rows[0].variant, rows=rows)
        plot_training([curve], run_dir / "training.png", window=min(50, max(1, len(rows) // 10)))

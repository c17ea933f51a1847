"""Where sweep cells run: local processes or Ray tasks.

Both executors run :func:`pulslam.sweep.cell.run_cell` on a :class:`CellTask` and report each
:class:`CellOutcome` through ``on_done`` as it arrives (the sweep records it at once). Both
stop launching cells once ``stop.requested`` is set (the sweep's first Ctrl-C or SIGTERM):

* ``local``: every cell is its own ``spawn``-ed process (a fresh interpreter, as a separate
  ``pulslam train`` would be), at most ``max_parallel`` at a time. Cells run in their own
  process group, so a terminal's Ctrl-C reaches only the sweep, which passes one SIGINT to each
  running cell: ``train`` then writes a checkpoint and returns. A second Ctrl-C kills them. A
  cell whose sweep dies (SIGKILL) exits within a second; its last checkpoint stays usable.
* ``ray``: one Ray task per cell asking for ``n_envs`` CPUs (its vector env), at most
  ``max_parallel`` in flight (default: the cluster's CPUs // the largest ``n_envs``, re-read
  as cells finish, so nodes that join are used). A local Ray instance with
  this machine's cores unless ``address`` names a cluster (or Ray is already initialised). On
  Ctrl-C the tasks are cancelled; a cancelled cell restarts from its newest periodic
  checkpoint next time.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import signal
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any

from pulslam.errors import InvalidArgumentError
from pulslam.ray_session import ray_session
from pulslam.sweep.cell import CellOutcome, CellTask, run_cell

EXECUTORS: tuple[str, ...] = ("local", "ray")
"""Executor names accepted by :func:`execute`."""


@dataclass
class StopRequest:
    """Set by the sweep's signal handler: ``requested`` on the first signal, ``hard`` on the
    second."""

    requested: bool = False
    hard: bool = False


OnStart = Callable[[CellTask], None]
OnDone = Callable[[CellOutcome], None]


def _interrupted(task: CellTask, error: str, started: float, status: str) -> CellOutcome:
    return CellOutcome(name=task.name, status=status, error=error, mode="",
                       start_timestep=0, timesteps=0, train_seconds=0.0,
                       wall_seconds=time.perf_counter() - started, host=os.uname().nodename)


# ------------------------------------------------------------------------------------ local
def _exit_with_parent(parent: int) -> None:
    """Exit this cell process when the sweep process is gone (SIGKILL, OOM kill)."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-sweep", daemon=True).start()


def _cell_process(conn: Connection, parent: int, task: CellTask) -> None:
    """Entry point of a local cell process."""
    os.setpgrp()  # a terminal's Ctrl-C goes to the sweep only; it forwards one SIGINT
    _exit_with_parent(parent)
    try:
        conn.send(run_cell(task))
    finally:
        conn.close()


def run_local(tasks: Sequence[CellTask], max_parallel: int, stop: StopRequest,
              on_start: OnStart, on_done: OnDone) -> None:
    """Run ``tasks`` in local processes, at most ``max_parallel`` at a time."""
    ctx = mp.get_context("spawn")
    queue = deque(tasks)
    running: dict[Any, tuple[Any, Connection, CellTask, float]] = {}
    forwarded = killed = False
    try:
        while queue or running:
            while queue and len(running) < max_parallel and not stop.requested:
                task = queue.popleft()
                receiver, sender = ctx.Pipe(duplex=False)
                proc = ctx.Process(target=_cell_process, args=(sender, os.getpid(), task),
                                   name=f"pulslam-sweep-{task.name}")
                on_start(task)
                proc.start()
                sender.close()
                running[proc.sentinel] = (proc, receiver, task, time.perf_counter())
            if not running:
                break
            if stop.requested and not forwarded:
                for proc, _, _, _ in running.values():
                    _signal(proc, signal.SIGINT)
                forwarded = True
            if stop.hard and not killed:
                for proc, _, _, _ in running.values():
                    _signal(proc, signal.SIGKILL)
                killed = True
            for sentinel in wait(list(running), timeout=0.5):
                proc, receiver, task, began = running.pop(sentinel)
                outcome = receiver.recv() if receiver.poll() else None
                receiver.close()
                proc.join()
                if outcome is None:
                    status = "interrupted" if stop.requested else "failed"
                    outcome = _interrupted(task, f"WorkerError: the cell's process exited with "
                                           f"code {proc.exitcode} before reporting", began,
                                           status)
                on_done(outcome)
    finally:
        for proc, receiver, _, _ in running.values():  # only on an error of the sweep itself
            _signal(proc, signal.SIGKILL)
            proc.join()
            receiver.close()


def _signal(proc: Any, signum: int) -> None:
    if proc.pid is not None and proc.exitcode is None:
        with contextlib.suppress(ProcessLookupError):
            os.kill(proc.pid, signum)


# -------------------------------------------------------------------------------------- ray
def run_ray(tasks: Sequence[CellTask], max_parallel: int | None, address: str | None,
            local_cpus: int, stop: StopRequest, on_start: OnStart, on_done: OnDone) -> None:
    """Run ``tasks`` as Ray tasks (see the module notes)."""
    with ray_session(address, local_cpus, cluster_logs=True) as ray:
        available = float(ray.cluster_resources().get("CPU", 0.0))
        for task in tasks:
            need = _cpus(task)
            if need > available:
                raise InvalidArgumentError(
                    f"cell {task.name!r} asks for {need} CPUs (n_envs) but the Ray cluster has "
                    f"{available:g}; lower n_envs or add nodes")
        remote = ray.remote(run_cell)
        queue = deque(tasks)
        running: dict[Any, tuple[CellTask, float]] = {}
        cancelled = False
        while queue or running:
            # Submit only what the cluster can run now, so a cell is "running" when it is
            # recorded so; re-read each round, a growing cluster takes more.
            limit = max_parallel or max(1, int(float(ray.cluster_resources().get("CPU", 0.0))
                                               // max(_cpus(t) for t in tasks)))
            while queue and len(running) < limit and not stop.requested:
                task = queue.popleft()
                on_start(task)
                ref = remote.options(num_cpus=_cpus(task), name=f"pulslam-sweep-{task.name}"
                                     ).remote(task)
                running[ref] = (task, time.perf_counter())
            if not running:
                break
            if stop.requested and not cancelled:
                for ref in running:
                    ray.cancel(ref, force=stop.hard)
                cancelled = True
            done, _ = ray.wait(list(running), num_returns=1, timeout=0.5)
            for ref in done:
                task, began = running.pop(ref)
                try:
                    outcome = ray.get(ref)
                except (ray.exceptions.TaskCancelledError, ray.exceptions.WorkerCrashedError):
                    outcome = _interrupted(task, "TaskCancelledError: cancelled by the sweep",
                                           began, "interrupted")
                except ray.exceptions.RayError as err:
                    text = str(err).strip().splitlines()
                    outcome = _interrupted(task, f"{type(err).__name__}: "
                                           f"{text[0] if text else ''}", began, "failed")
                on_done(outcome)


def cores() -> int:
    """CPU cores usable by this process (what ``train`` takes as its default ``n_envs``)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _cpus(task: CellTask) -> int:
    return int(task.settings.n_envs or cores())


def default_max_parallel(tasks: Sequence[CellTask]) -> int:
    """Local cells at once by default: CPU cores // the largest ``n_envs`` (at least 1)."""
    widest = max((_cpus(t) for t in tasks), default=1)
    return max(1, cores() // widest)


def execute(tasks: Sequence[CellTask], executor: str, *, max_parallel: int | None,
            address: str | None, stop: StopRequest, on_start: OnStart, on_done: OnDone) -> None:
    """Run ``tasks`` with ``executor`` (``local`` or ``ray``)."""
    if executor not in EXECUTORS:
        raise InvalidArgumentError(f"executor {executor!r}: use one of {', '.join(EXECUTORS)}")
    if max_parallel is not None and (isinstance(max_parallel, bool) or max_parallel < 1):
        raise InvalidArgumentError(f"max_parallel must be an integer >= 1, got {max_parallel!r}")
    if address and executor != "ray":
        raise InvalidArgumentError("address applies to the 'ray' executor only")
    if not tasks:
        return
    if executor == "local":
        run_local(tasks, max_parallel or default_max_parallel(tasks), stop, on_start, on_done)
    else:
        run_ray(tasks, max_parallel, address, cores(), stop, on_start, on_done)

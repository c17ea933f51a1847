"""Where episodes run: in this process, in local worker processes, or on Ray."""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence

from pulslam.errors import InvalidArgumentError
from pulslam.evaluation.spec import TrialTask
from pulslam.evaluation.trial import TrialOutcome, run_trial
from pulslam.ray_session import ray_session

EXECUTORS = ("process", "ray")


def check_executor(executor: str, jobs: int) -> None:
    """Refuse an unknown executor or a job count below 1 (naming the parameter)."""
    if executor not in EXECUTORS:
        raise InvalidArgumentError(f"executor: {executor!r}; use 'process' or 'ray'")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise InvalidArgumentError(f"jobs: must be an integer of at least 1, got {jobs!r}")


def execute(
    tasks: Sequence[TrialTask],
    jobs: int,
    executor: str,
    ray_address: str | None,
    on_done: Callable[[TrialOutcome], None],
) -> None:
    """Run ``tasks`` and call ``on_done`` in this process as each one finishes."""
    check_executor(executor, jobs)
    if not tasks:
        return
    if executor == "ray":
        _execute_ray(tasks, jobs, ray_address, on_done)
        return
    if jobs == 1:
        for task in tasks:
            on_done(run_trial(task))
        return
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    # "spawn": workers import a clean interpreter (no forked numba/torch thread state).
    with ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("spawn"),
                             initializer=_exit_with_parent, initargs=(os.getpid(),)) as pool:
        futures = [pool.submit(run_trial, t) for t in tasks]
        for future in as_completed(futures):
            on_done(future.result())


def _exit_with_parent(parent: int) -> None:
    """Worker initializer: exit when the evaluating process is gone (SIGKILL, OOM kill).

    Without it an orphaned worker finishes its episode, then blocks forever writing the result
    into the queue of the dead parent (every worker holds the queue's read end too).
    """
    import threading
    import time

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _execute_ray(
    tasks: Sequence[TrialTask],
    jobs: int,
    address: str | None,
    on_done: Callable[[TrialOutcome], None],
) -> None:
    with ray_session(address, local_cpus=jobs, cluster_logs=False) as ray:
        remote = ray.remote(run_trial)
        pending = [remote.remote(t) for t in tasks]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            on_done(ray.get(done[0]))

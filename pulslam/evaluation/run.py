"""The evaluation loop: check every input, lock the folder, run the missing episodes, report."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pulslam.evaluation.executors import check_executor, execute
from pulslam.evaluation.report import write_report
from pulslam.evaluation.results import (
    EPISODES_FILE,
    RUN_FILE,
    check_run_json,
    config_digest,
    episode_file,
    policy_digest,
    reusable_episodes,
    row_order,
    run_identity,
    save_arrays,
    world_digest,
    write_episodes,
)
from pulslam.evaluation.spec import EvalSpec, make_tasks, world_labels
from pulslam.evaluation.trial import TrialOutcome
from pulslam.outputs import FolderLock, check_output_folder, claim_output_folder

RESULTS_KIND = "evaluate"


def evaluate(
    spec: EvalSpec,
    out: Path,
    jobs: int = 1,
    executor: str = "process",
    ray_address: str | None = None,
    progress: Callable[[dict[str, Any], int, int], None] | None = None,
    force: bool = False,
) -> list[dict[str, Any]]:
    """Run every missing episode of ``spec`` into ``out``, then write the table and figures.

    Episodes already in ``out/episodes.csv`` (with their arrays) are skipped, so an
    interrupted run re-run with the same arguments and inputs finishes only the missing ones.
    Every input is checked before the folder is created.

    Args:
        spec: what to run.
        out: results folder (created). A non-empty folder that holds no pulslam results is
            refused unless ``force``; a folder of other arguments or other input content is
            always refused; a second process on the same folder is refused (folder lock).
        jobs: parallel worker processes (or Ray CPUs); results do not depend on it.
        executor: ``"process"`` (local processes) or ``"ray"`` (optional extra).
        ray_address: address of an existing Ray cluster; ``None`` = a local instance.
        progress: ``progress(row, done, total)`` after each finished episode.
        force: write into a non-empty folder of other files.

    Returns:
        All episode rows in table order.
    """
    spec.validate()
    check_executor(executor, jobs)
    out = Path(out)
    check_output_folder(out, RESULTS_KIND, force, (RUN_FILE,))
    identity = run_identity(spec, *check_inputs(spec))
    existed = out.exists()
    out.mkdir(parents=True, exist_ok=True)
    try:
        with FolderLock(out):
            check_run_json(out, identity)
            claim_output_folder(out, RESULTS_KIND)
            return _run_missing(spec, out, jobs, executor, ray_address, progress)
    except BaseException:
        if not existed and out.is_dir() and not any(out.iterdir()):
            out.rmdir()
        raise


def _run_missing(
    spec: EvalSpec,
    out: Path,
    jobs: int,
    executor: str,
    ray_address: str | None,
    progress: Callable[[dict[str, Any], int, int], None] | None,
) -> list[dict[str, Any]]:
    labels = world_labels(spec.worlds)
    csv_path = out / EPISODES_FILE
    rows = reusable_episodes(out, spec)
    tasks = [t for t in make_tasks(spec) if (t.world, t.method, t.trial) not in rows]
    total = len(rows) + len(tasks)

    def on_done(outcome: TrialOutcome) -> None:
        r = outcome.row
        save_arrays(episode_file(out, labels[r["world"]], r["method"], r["trial"]),
                    outcome.arrays)
        rows[(r["world"], r["method"], r["trial"])] = r
        write_episodes(csv_path, rows.values(), spec)
        if progress is not None:
            progress(r, len(rows), total)

    execute(tasks, jobs, executor, ray_address, on_done)
    ordered = sorted(rows.values(), key=row_order(spec))
    write_episodes(csv_path, ordered, spec)
    write_report(out, spec, ordered)
    return ordered


def check_inputs(spec: EvalSpec) -> tuple[dict[str, str], dict[str, Any]]:
    """Fail before running anything: unknown worlds, unreadable policies, a bad config.

    Returns ``(policy digests, input digests)`` for ``run.json``: each policy method's
    :func:`~pulslam.evaluation.results.policy_digest`, and the SHA-256 of the resolved
    config and of each world's content.
    """
    from pulslam.config import load_config
    from pulslam.sims import load_world

    config = load_config(spec.config_path, spec.overrides)
    inputs = {"config": config_digest(config),
              "worlds": {w: world_digest(load_world(w)) for w in spec.worlds}}
    digests = {}
    for method in spec.methods:
        model = spec.model_for(method)
        if model is not None:
            digests[method] = policy_digest(model)
    return digests, inputs


def default_jobs() -> int:
    """Worker processes by default: the machine's cores."""
    return max(1, os.cpu_count() or 1)

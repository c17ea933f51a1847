"""Evaluation harness: methods × worlds × trials → episodes, the paper's Table 2 and figures.

Every method runs in the same :class:`~pulslam.run.ExplorationRun` through the same episode
loop. Trial ``i`` has seed ``seed + i`` in every world and method, and the seed alone picks the
start pose, so all methods of one trial see the same start and noise stream, and
``pulslam explore --seed`` with a trial's seed replays it (``episodes.csv`` holds each row's
command).

Methods:

* ``frontier``, ``rrt`` — the planners; they end when they declare exploration finished.
* ``pul`` — the shipped ``full`` policy (PUR + LSD), or ``policy_paths["pul"]``.
* ``dasl`` — the shipped ``baseline`` policy (DA-SLAM reward, no LSD), or
  ``policy_paths["dasl"]``.
  The RL methods end on LSD's map-update stagnation, their automatic termination.

All episodes end at ``max_time`` (reason ``"timeout"``) and at the first collision.

Modules: :mod:`~pulslam.evaluation.spec` (what runs), :mod:`~pulslam.evaluation.trial` (one
episode), :mod:`~pulslam.evaluation.executors` (where), :mod:`~pulslam.evaluation.results`
(the results folder and what a re-run reuses), :mod:`~pulslam.evaluation.report` (tables and
figures), :mod:`~pulslam.evaluation.run` (the loop).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pulslam.evaluation.executors import execute
from pulslam.evaluation.report import (
    PAPER_TABLE2,
    REFERENCE_METHOD,
    TABLE_FORMATS,
    Summary,
    efficiency,
    format_table,
    format_table_csv,
    format_table_json,
    format_table_md,
    format_table_text,
    representative_trial,
    summarise,
    write_report,
)
from pulslam.evaluation.results import (
    episode_file,
    load_arrays,
    policy_digest,
    read_episodes,
    save_arrays,
    write_episodes,
)
from pulslam.evaluation.run import check_inputs, default_jobs, evaluate
from pulslam.evaluation.spec import (
    METHOD_LABELS,
    METHODS,
    SEED_RULE,
    EvalSpec,
    TrialTask,
    explore_command,
    make_tasks,
    replay_command,
    trial_seed,
    trial_start,
    world_labels,
    world_slug,
)
from pulslam.evaluation.trial import (
    CURVE_STRIDE,
    EPISODE_COLUMNS,
    TrialOutcome,
    make_method_explorer,
    run_trial,
)


def load_episode_arrays(
    out: Path, world: str, method: str, trial: int, worlds: tuple[str, ...] | None = None
) -> dict[str, np.ndarray]:
    """The arrays stored for one finished episode (``worlds``: the evaluation's world list,
    which decides the world's folder label when two worlds share a file name)."""
    label = world_labels(worlds or (world,))[world]
    return load_arrays(episode_file(Path(out), label, method, trial))


__all__ = [
    "CURVE_STRIDE",
    "EPISODE_COLUMNS",
    "METHODS",
    "METHOD_LABELS",
    "PAPER_TABLE2",
    "REFERENCE_METHOD",
    "SEED_RULE",
    "TABLE_FORMATS",
    "EvalSpec",
    "Summary",
    "TrialOutcome",
    "TrialTask",
    "check_inputs",
    "default_jobs",
    "efficiency",
    "episode_file",
    "evaluate",
    "execute",
    "explore_command",
    "format_table",
    "format_table_csv",
    "format_table_json",
    "format_table_md",
    "format_table_text",
    "load_episode_arrays",
    "make_method_explorer",
    "make_tasks",
    "policy_digest",
    "read_episodes",
    "replay_command",
    "representative_trial",
    "run_trial",
    "save_arrays",
    "summarise",
    "trial_seed",
    "trial_start",
    "world_labels",
    "world_slug",
    "write_episodes",
    "write_report",
]

"""One evaluation episode: the explorer of a method, the run, its CSV row and its arrays.

Every method runs in the same :class:`~pulslam.run.ExplorationRun` (same simulator, SLAM
backend, robot limits) through the same episode loop
(:func:`pulslam.explore.runner.run_episode`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from pulslam.errors import InvalidArgumentError, UnknownNameError
from pulslam.evaluation.spec import METHODS, TrialTask, replay_command, trial_start

EPISODE_COLUMNS = (
    "world",
    "method",
    "trial",
    "seed",
    "time_s",
    "path_m",
    "completeness",
    "completeness_free",
    "coverage",
    "collisions",
    "termination_reason",
    "steps",
    "wall_seconds",
    "ate_m",
    "command",
)
"""Columns of ``episodes.csv``; ``command`` is the ``pulslam explore`` line that replays the
row (:func:`~pulslam.evaluation.spec.replay_command`)."""

ARRAY_KEYS = ("curve", "true_path", "estimated_path", "grid_state", "grid_origin",
              "grid_resolution", "time", "completeness", "d_opt")
"""Arrays every stored episode has (``episodes/<world>/<method>/trial_<k>.npz``); the file
is also the episode's trace (:func:`pulslam.trace.read_trace`), whose columns these last
names check for."""

CURVE_STRIDE = 5
"""Steps between samples of ``curve`` = (time s, path m, c_t) (1 s of simulated time at
5 Hz); the trace holds every step."""


def make_method_explorer(
    method: str, config: Any = None, seed: int | None = None, model: str | None = None
) -> Any:
    """An explorer for an evaluation method (``frontier``, ``rrt``, ``pul``, ``dasl``) or any
    registered explorer name (``policy`` …).

    ``pul`` / ``dasl`` load ``model`` when given, else their shipped policy (``full`` /
    ``baseline``).
    """
    from pulslam.explore.base import explorer_names, make_explorer

    if method in METHODS:
        name, shipped = METHODS[method]
    elif method in explorer_names():
        name, shipped = method, None
    else:
        known = sorted(set(METHODS) | set(explorer_names()))
        raise UnknownNameError(
            f"unknown exploration method {method!r}; known methods: {', '.join(known)}"
        )
    if name == "policy":
        return make_explorer(name, config, seed=seed, model=model or shipped)
    if model is not None:
        raise InvalidArgumentError(f"model: a policy applies to policy methods, not {method!r}")
    return make_explorer(name, config, seed=seed)


@dataclass
class TrialOutcome:
    """The result of one :class:`TrialTask`: its CSV row and its arrays."""

    row: dict[str, Any]
    arrays: dict[str, np.ndarray]


def run_trial(task: TrialTask) -> TrialOutcome:
    """Run one episode (in any process) and return its row and arrays."""
    from pulslam.config import load_config
    from pulslam.explore.runner import run_episode
    from pulslam.run import ExplorationRun
    from pulslam.sims import load_world

    config = load_config(task.config_path, task.overrides)
    world = load_world(task.world)
    explorer = make_method_explorer(task.method, config, seed=task.seed, model=task.model)
    run = ExplorationRun(world, task.backend, config, seed=task.seed)
    run.reset(seed=task.seed, start=trial_start(world, task.seed))
    meta = {"world": task.world, "method": task.method, "trial": task.trial,
            "seed": task.seed, "backend": task.backend, "max_time": task.max_time,
            "policy": task.model}
    result = run_episode(run, explorer, max_time=task.max_time, trace=True, trace_meta=meta)
    trace = result.trace
    m = result.metrics
    row = {
        "world": task.world,
        "method": task.method,
        "trial": task.trial,
        "seed": task.seed,
        "time_s": float(m.time_s),
        "path_m": float(m.path_m),
        "completeness": float(m.completeness),
        "completeness_free": float(m.completeness_free),
        "coverage": float(m.coverage),
        "collisions": int(m.collisions),
        "termination_reason": result.termination_reason,
        "steps": int(m.steps),
        "wall_seconds": round(float(result.wall_seconds), 3),
        "ate_m": float(m.ate_rmse),
        "command": replay_command(task),
    }
    keep = (trace["step"] % CURVE_STRIDE == 0) | (trace["step"] == trace["step"][-1])
    curve = np.column_stack((trace["time"], trace["path_length"], trace["coverage"]))[keep]
    arrays = {"curve": curve, **trace.arrays()}
    return TrialOutcome(row=row, arrays=arrays)

"""Evaluation harness: methods × worlds × trials → episodes, the paper's Table 2 and figures.

Every method runs in the same :class:`~pulslam.run.ExplorationRun` (same simulator, SLAM
backend, robot limits) through the same episode loop
(:func:`pulslam.explore.runner.run_episode`). A trial's seed is derived from the base seed,
the world and the trial index only, so all methods of one trial see the same start pose and
the same noise stream.

Methods:

* ``frontier``, ``rrt`` — the planners; they end when they declare exploration finished.
* ``pul`` — the shipped ``full`` policy (PUR + LSD), or ``policy_paths["pul"]``.
* ``dasl`` — the shipped ``baseline`` policy (DA-SLAM reward, no LSD), or
  ``policy_paths["dasl"]``.
  The RL methods end on LSD's map-update stagnation, their automatic termination.

All episodes end at ``max_time`` (reason ``"timeout"``) and at the first collision.

Results folder layout (``out``):

* ``run.json`` — the arguments and each policy's :func:`policy_digest`; a re-run with other
  arguments, or with other weights or configs behind the same policy names, is refused.
* ``episodes.csv`` — one row per finished episode (rewritten atomically after each).
* ``episodes/<world>/<method>/trial_<k>.npz`` — curves (time, path, coverage), true and
  estimated trajectories and the final SLAM map of each episode.
* ``table.md`` / ``table.csv`` — mean ± std per world × method with the paper's numbers.
* ``coverage_vs_time_<world>.png``, ``coverage_vs_path_<world>.png``,
  ``trajectories_<world>.png``.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import zlib
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pulslam.atomic import write_bytes, write_json, write_text
from pulslam.errors import InvalidArgumentError, ResultsError, UnknownNameError

METHODS: dict[str, tuple[str, str | None]] = {
    "frontier": ("frontier", None),
    "rrt": ("rrt", None),
    "dasl": ("policy", "baseline"),
    "pul": ("policy", "full"),
}
"""Evaluation method → (registered explorer, shipped policy name or ``None``)."""

METHOD_LABELS = {"frontier": "Frontier", "rrt": "RRT", "dasl": "DA-SLAM", "pul": "Ours (PUL)"}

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
)

CURVE_STRIDE = 5
"""Steps between stored samples of the coverage curves (1 s of simulated time at 5 Hz)."""


@dataclass(frozen=True)
class EvalSpec:
    """What an evaluation runs; equal specs write identical tables.

    Attributes:
        worlds: built-in world names or map files.
        methods: keys of :data:`METHODS`.
        trials: trials per world × method (≥ 1).
        seed: base seed; trial seeds derive from it (:func:`trial_seed`).
        backend: SLAM backend of every run.
        max_time: common time cap, simulated seconds.
        policy_paths: model overrides for ``pul`` / ``dasl`` (a shipped name, folder or zip).
        config_path: optional YAML config of the runs (``sim``, ``slam``, ``explore`` …).
        overrides: ``key=value`` config overrides.
    """

    worlds: tuple[str, ...]
    methods: tuple[str, ...]
    trials: int = 10
    seed: int = 0
    backend: str = "gtsam"
    max_time: float = 1000.0
    policy_paths: dict[str, str] = field(default_factory=dict)
    config_path: str | None = None
    overrides: tuple[str, ...] = ()

    def validate(self) -> None:
        """Raise a clear error for an empty or unknown world/method list or bad numbers."""
        if not self.worlds:
            raise InvalidArgumentError("--worlds: give at least one world")
        if not self.methods:
            raise InvalidArgumentError("--methods: give at least one method")
        from pulslam.explore.base import explorer_names

        for method in self.methods:
            if method not in METHODS and method not in explorer_names():  # plugins too
                known = sorted(set(METHODS) | set(explorer_names()))
                raise UnknownNameError(
                    f"unknown method {method!r}; known methods: {', '.join(known)}"
                )
        if len(set(self.methods)) != len(self.methods) or len(set(self.worlds)) != len(
            self.worlds
        ):
            raise InvalidArgumentError("--worlds/--methods: names must not repeat")
        if self.trials < 1:
            raise InvalidArgumentError(f"--trials must be at least 1, got {self.trials}")
        if not (self.max_time > 0 and math.isfinite(self.max_time)):
            raise InvalidArgumentError(f"--max-time must be positive, got {self.max_time}")
        for key in self.policy_paths:
            if key not in ("pul", "dasl"):
                raise InvalidArgumentError(f"policy override for {key!r}: only pul and dasl")

    def model_for(self, method: str) -> str | None:
        """The policy model of ``method``: its override, its shipped policy, or ``None``."""
        return self.policy_paths.get(method) or METHODS.get(method, (method, None))[1]

    def to_json(self) -> dict[str, Any]:
        """The spec as JSON (``run.json``)."""
        data = asdict(self)
        data["worlds"] = list(self.worlds)
        data["methods"] = list(self.methods)
        data["overrides"] = list(self.overrides)
        return data


@dataclass(frozen=True)
class TrialTask:
    """One episode to run: picklable, so it can go to another process or a Ray worker."""

    world: str
    method: str
    trial: int
    seed: int
    backend: str
    max_time: float
    config_path: str | None
    overrides: tuple[str, ...]
    model: str | None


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
        raise InvalidArgumentError(f"--policy applies to policy methods, not {method!r}")
    return make_explorer(name, config, seed=seed)


def trial_seed(base_seed: int, world: str, trial: int) -> int:
    """Seed of one trial: a function of the base seed, the world's name and the trial only.

    The world name enters through its CRC-32 so the seed is stable across Python processes
    (``hash()`` of a string is salted per process).
    """
    seq = np.random.SeedSequence([int(base_seed), zlib.crc32(world.encode()), int(trial)])
    return int(seq.generate_state(1, dtype=np.uint32)[0])


def trial_start(world: Any, trial: int) -> np.ndarray:
    """Start pose of a trial: the world's start poses in turn (trial k → pose k mod K)."""
    starts = np.asarray(world.start_poses, dtype=np.float64).reshape(-1, 3)
    return starts[trial % len(starts)].copy()


def make_tasks(spec: EvalSpec) -> list[TrialTask]:
    """Every episode of ``spec`` in table order (world, method, trial)."""
    tasks = []
    for world in spec.worlds:
        for method in spec.methods:
            model = spec.model_for(method)
            for trial in range(spec.trials):
                tasks.append(
                    TrialTask(
                        world=world,
                        method=method,
                        trial=trial,
                        seed=trial_seed(spec.seed, world, trial),
                        backend=spec.backend,
                        max_time=spec.max_time,
                        config_path=spec.config_path,
                        overrides=tuple(spec.overrides),
                        model=model,
                    )
                )
    return tasks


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
    first = run.reset(seed=task.seed, start=trial_start(world, task.trial))
    curve: list[tuple[float, float, float]] = [(first.time, 0.0, first.coverage)]

    def record(r: Any, report: Any) -> None:
        if report.step % CURVE_STRIDE == 0:
            curve.append((report.time, r.path_length, report.coverage))

    result = run_episode(run, explorer, max_time=task.max_time, on_step=record)
    last = run.last
    curve.append((last.time, run.path_length, last.coverage))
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
    }
    grid = run.grid
    arrays = {
        "curve": np.asarray(curve, dtype=np.float64),
        "true_path": run.true_path,
        "estimated_path": np.asarray(run.backend.trajectory(), dtype=np.float64),
        "grid_state": grid.state(),
        "grid_origin": np.asarray(grid.origin, dtype=np.float64),
        "grid_resolution": np.array([grid.resolution], dtype=np.float64),
    }
    return TrialOutcome(row=row, arrays=arrays)


# ---------------------------------------------------------------------------- results folder
def _episode_file(out: Path, world: str, method: str, trial: int) -> Path:
    return out / "episodes" / _slug(world) / method / f"trial_{trial:03d}.npz"


def _slug(world: str) -> str:
    """A folder name for a world given by name or path."""
    if world.startswith("generated:"):  # generated:rooms/17 → generated-rooms-17 (unique)
        return world.replace(":", "-").replace("/", "-")
    return Path(world).stem if ("/" in world or world.endswith((".yaml", ".yml"))) else world


def _save_arrays(path: Path, arrays: dict[str, np.ndarray]) -> None:
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    write_bytes(path, buffer.getvalue())


def load_episode_arrays(out: Path, world: str, method: str, trial: int) -> dict[str, np.ndarray]:
    """The arrays stored for one finished episode."""
    with np.load(_episode_file(out, world, method, trial)) as data:
        return {k: data[k] for k in data.files}


def read_episodes(path: Path) -> list[dict[str, Any]]:
    """Rows of an ``episodes.csv`` with numeric columns converted."""
    if not path.is_file():
        return []
    ints = {"trial", "seed", "collisions", "steps"}
    floats = {"time_s", "path_m", "completeness", "completeness_free", "coverage",
              "wall_seconds", "ate_m"}
    rows = []
    with path.open(newline="") as handle:
        for raw in csv.DictReader(handle):
            row: dict[str, Any] = dict(raw)
            for key in ints & row.keys():
                row[key] = int(row[key])
            for key in floats & row.keys():
                row[key] = float(row[key])
            rows.append(row)
    return rows


def write_episodes(path: Path, rows: Iterable[dict[str, Any]], spec: EvalSpec) -> None:
    """Write rows atomically, sorted in table order (so any ``--jobs`` gives the same file)."""
    order = _row_order(spec)
    ordered = sorted(rows, key=lambda r: order(r))
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=EPISODE_COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in ordered:
        writer.writerow({k: row[k] for k in EPISODE_COLUMNS})
    write_text(path, buffer.getvalue())


def _row_order(spec: EvalSpec) -> Callable[[dict[str, Any]], tuple[int, int, int]]:
    worlds = {w: i for i, w in enumerate(spec.worlds)}
    methods = {m: i for i, m in enumerate(spec.methods)}
    return lambda r: (worlds[r["world"]], methods[r["method"]], int(r["trial"]))


def _check_run_json(out: Path, spec: EvalSpec, digests: dict[str, str]) -> None:
    path = out / "run.json"
    wanted = {**spec.to_json(), "policy_digests": digests}
    if path.is_file():
        try:
            found = json.loads(path.read_text())
        except json.JSONDecodeError:
            raise ResultsError(f"{path}: not valid JSON; use another --out folder") from None
        if found != wanted:
            diff = sorted(k for k in set(found) | set(wanted) if found.get(k) != wanted.get(k))
            raise ResultsError(
                f"--out {out}: holds results of different arguments ({', '.join(diff)}); "
                "use another folder or the same arguments"
            )
    else:
        if (out / "episodes.csv").exists():
            raise ResultsError(f"--out {out}: has episodes.csv but no run.json; use another folder")
        write_json(path, wanted)


# ------------------------------------------------------------------------------- executors
def _execute(
    tasks: Sequence[TrialTask],
    jobs: int,
    executor: str,
    ray_address: str | None,
    on_done: Callable[[TrialOutcome], None],
) -> None:
    if not tasks:
        return
    if executor == "ray":
        _execute_ray(tasks, jobs, ray_address, on_done)
    elif executor == "process":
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
    else:
        raise InvalidArgumentError(f"--executor {executor!r}: use 'process' or 'ray'")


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
    try:
        import ray
    except ImportError:
        raise InvalidArgumentError(
            "--executor ray needs the optional extra: pip install 'pulslam[ray]'"
        ) from None
    started_here = not ray.is_initialized()
    if started_here:
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=jobs, include_dashboard=False, log_to_driver=False)
    try:
        remote = ray.remote(run_trial)
        pending = [remote.remote(t) for t in tasks]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            on_done(ray.get(done[0]))
    finally:
        if started_here:
            ray.shutdown()


# -------------------------------------------------------------------------------- evaluate
def evaluate(
    spec: EvalSpec,
    out: Path,
    jobs: int = 1,
    executor: str = "process",
    ray_address: str | None = None,
    progress: Callable[[dict[str, Any], int, int], None] | None = None,
) -> list[dict[str, Any]]:
    """Run every missing episode of ``spec`` into ``out``, then write the table and figures.

    Episodes already in ``out/episodes.csv`` (with their arrays) are skipped, so an
    interrupted run re-run with the same arguments finishes only the missing ones.

    Args:
        spec: what to run.
        out: results folder (created).
        jobs: parallel worker processes (or Ray CPUs); results do not depend on it.
        executor: ``"process"`` (local processes) or ``"ray"`` (optional extra).
        ray_address: address of an existing Ray cluster; ``None`` = a local instance.
        progress: ``progress(row, done, total)`` after each finished episode.

    Returns:
        All episode rows in table order.
    """
    spec.validate()
    if jobs < 1:
        raise InvalidArgumentError(f"--jobs must be at least 1, got {jobs}")
    digests = _check_inputs(spec)
    out.mkdir(parents=True, exist_ok=True)
    _check_run_json(out, spec, digests)
    csv_path = out / "episodes.csv"
    rows = {
        (r["world"], r["method"], r["trial"]): r
        for r in read_episodes(csv_path)
        if _episode_file(out, r["world"], r["method"], r["trial"]).is_file()
    }
    tasks = [t for t in make_tasks(spec) if (t.world, t.method, t.trial) not in rows]
    total = len(rows) + len(tasks)

    def on_done(outcome: TrialOutcome) -> None:
        r = outcome.row
        _save_arrays(_episode_file(out, r["world"], r["method"], r["trial"]), outcome.arrays)
        rows[(r["world"], r["method"], r["trial"])] = r
        write_episodes(csv_path, rows.values(), spec)
        if progress is not None:
            progress(r, len(rows), total)

    _execute(tasks, jobs, executor, ray_address, on_done)
    ordered = sorted(rows.values(), key=_row_order(spec))
    write_episodes(csv_path, ordered, spec)
    write_report(out, spec, ordered)
    return ordered


def _check_inputs(spec: EvalSpec) -> dict[str, str]:
    """Fail before running anything: unknown worlds, unreadable policies, a bad config.

    Returns each policy method's :func:`policy_digest`, recorded in ``run.json``.
    """
    from pulslam.config import load_config
    from pulslam.sims import load_world

    load_config(spec.config_path, spec.overrides)
    for world in spec.worlds:
        load_world(world)
    digests = {}
    for method in spec.methods:
        model = spec.model_for(method)
        if model is not None:
            digests[method] = policy_digest(model)
    return digests


def policy_digest(model: str) -> str:
    """SHA-256 of a policy's weights file and of the config it acts with (its LSD stop too).

    ``run.json`` records it per policy method, so a results folder made with other weights
    (say, before a shipped policy was retrained) is refused instead of silently resumed.
    """
    import hashlib

    from pulslam.explore.policy import load_policy

    loaded = load_policy(model)
    h = hashlib.sha256(Path(loaded.source).read_bytes())
    h.update(loaded.config.model_dump_json().encode())
    return h.hexdigest()


# ---------------------------------------------------------------------------------- report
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
    from pulslam.plots.evaluation import plot_coverage_curves, plot_trajectories

    for world in spec.worlds:
        world_rows = [r for r in rows if r["world"] == world]
        if not world_rows:
            continue
        curves: dict[str, list[np.ndarray]] = {}
        panels = []
        for method in spec.methods:
            sel = [r for r in world_rows if r["method"] == method]
            if not sel:
                continue
            curves[METHOD_LABELS.get(method, method)] = [
                load_episode_arrays(out, world, method, r["trial"])["curve"] for r in sel
            ]
            rep = representative_trial(sel)
            arrays = load_episode_arrays(out, world, method, rep["trial"])
            panels.append((f"{METHOD_LABELS.get(method, method)} (trial {rep['trial']})", arrays))
        slug = _slug(world)
        plot_coverage_curves(out / f"coverage_vs_time_{slug}.png", curves, x="time", title=slug)
        plot_coverage_curves(out / f"coverage_vs_path_{slug}.png", curves, x="path", title=slug)
        plot_trajectories(out / f"trajectories_{slug}.png", panels, title=slug)


def _best(summaries: Sequence[Summary], world: str) -> dict[str, str]:
    """The method with the best mean of each column in ``world``.

    Time and path length are only compared among methods that never collided in that world:
    an episode cut short by a crash is fast and short, not good. Completeness compares all.
    """
    sel = [s for s in summaries if s.world == world]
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
    for world in spec.worlds:
        best = _best(summaries, world)
        for s in (x for x in summaries if x.world == world):
            paper = PAPER_TABLE2.get(_slug(world), {}).get(s.method)
            pcols = [f"{v:.2f}" for v in paper] if paper else ["–", "–", "–"]
            cells = [
                _slug(world),
                METHOD_LABELS.get(s.method, s.method),
                _cell(s.time_mean, s.time_std, best.get("time") == s.method),
                _cell(s.path_mean, s.path_std, best.get("path") == s.method),
                _cell(s.completeness_mean, s.completeness_std,
                      best.get("completeness") == s.method),
                f"{s.finished}/{s.n}",
                f"{s.collisions}/{s.n}",
                *pcols,
            ]
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _cell(mean: float, std: float, bold: bool) -> str:
    text = f"{mean:.2f} ± {std:.2f}"
    return f"**{text}**" if bold else text


def format_table_csv(summaries: Sequence[Summary]) -> str:
    """The summaries as CSV (one row per world × method), with the paper's values."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(
        [
            "world", "method", "n", "time_mean", "time_std", "path_mean", "path_std",
            "completeness_mean", "completeness_std", "finished", "collisions",
            "paper_time", "paper_path", "paper_completeness",
        ]
    )
    for s in summaries:
        paper = PAPER_TABLE2.get(_slug(s.world), {}).get(s.method, ("", "", ""))
        writer.writerow(
            [
                s.world, s.method, s.n, f"{s.time_mean:.6g}", f"{s.time_std:.6g}",
                f"{s.path_mean:.6g}", f"{s.path_std:.6g}", f"{s.completeness_mean:.6g}",
                f"{s.completeness_std:.6g}", s.finished, s.collisions, *paper,
            ]
        )
    return buffer.getvalue()


def default_jobs() -> int:
    """Worker processes by default: the machine's cores."""
    return max(1, os.cpu_count() or 1)


__all__ = [
    "EPISODE_COLUMNS",
    "METHODS",
    "PAPER_TABLE2",
    "EvalSpec",
    "Summary",
    "TrialTask",
    "default_jobs",
    "evaluate",
    "format_table_md",
    "make_method_explorer",
    "make_tasks",
    "read_episodes",
    "representative_trial",
    "run_trial",
    "summarise",
    "trial_seed",
]

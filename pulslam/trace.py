"""Episode traces: one row per step of an episode, saved as ``.npz`` and CSV.

A trace is what a figure or an analysis needs without re-running the episode. Row ``k``
describes the state after step ``k`` (row 0 is the reset), the reward of the step that led to
it, and the command the method chose in that state (executed from ``time[k]`` to
``time[k+1]``; empty on the last row). :data:`COLUMNS` lists every column with its unit.

Writers: :class:`EpisodeTrace` (fed by :func:`pulslam.explore.runner.run_episode`, so
``explore``, ``evaluate`` and ``demo`` record one per episode) and :class:`TraceRecorder`
(a ``gymnasium.Wrapper`` around :class:`pulslam.env.ExplorationEnv`). Reader:
:func:`read_trace`. Files are written atomically (:mod:`pulslam.atomic`).

The ``completeness`` column is the measure of the evaluation table
(:meth:`pulslam.run.ExplorationRun.completeness`), so a curve drawn from it ends at the
table's value.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from pulslam.atomic import write_bytes, write_text
from pulslam.errors import DataFormatError, InvalidArgumentError

COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("step", "", "steps since reset (0 = the reset)"),
    ("time", "s", "simulated time"),
    ("x_true", "m", "ground-truth x, world frame"),
    ("y_true", "m", "ground-truth y, world frame"),
    ("theta_true", "rad", "ground-truth heading, (−π, π]"),
    ("x_est", "m", "SLAM estimate x as reported at this step (online, not smoothed)"),
    ("y_est", "m", "SLAM estimate y"),
    ("theta_est", "rad", "SLAM estimate heading"),
    ("cov_xx", "m²", "pose covariance Σ[0,0] (robot-local tangent frame, GTSAM Pose2)"),
    ("cov_xy", "m²", "Σ[0,1]"),
    ("cov_xtheta", "m·rad", "Σ[0,2]"),
    ("cov_yy", "m²", "Σ[1,1]"),
    ("cov_ytheta", "m·rad", "Σ[1,2]"),
    ("cov_thetatheta", "rad²", "Σ[2,2]"),
    ("d_opt", "", "D-optimality f(Σ) of the pose covariance (the backend's)"),
    ("known_area", "m²", "SLAM grid area observed at least once (free or occupied)"),
    ("coverage", "", "c_t = known_area / world free area, clipped to 1 (the observation)"),
    ("completeness", "", "share of the world's free cells the SLAM map knows (the table's)"),
    ("delta_area", "m²", "Δc_t, map area added by the step into this row"),
    ("distance", "m", "d_t, distance moved by the SLAM estimate in that step"),
    ("path_length", "m", "length of the true path so far"),
    ("collided", "", "1 if the simulator reported a collision in that step"),
    ("loop_closures", "", "accepted loop closures so far"),
    ("v", "m/s", "commanded linear speed chosen here (NaN on the last row)"),
    ("omega", "rad/s", "commanded turn rate chosen here (NaN on the last row)"),
    ("action", "", "discrete action index chosen here (−1: none, e.g. frontier)"),
    ("reward", "", "R_t of the step into this row (eq. 1; NaN on row 0)"),
    ("reward_base", "", "the constant of eq. 1's branch"),
    ("reward_uncertainty", "", "tanh(η / f(Σ)) of the progress branch"),
    ("path_penalty", "", "P_t of eq. 2"),
    ("efficiency", "m²/m", "η_t = Δc_t / d_t"),
    ("reward_branch", "", "progress | idle | terminal (empty on row 0)"),
    ("lsd_similarity", "", "LSD lidar similarity I (eq. 8; NaN without an agent)"),
    ("lsd_counter", "", "LSD static-frame counter (eq. 9; NaN without an agent)"),
    ("lsd_stagnant_time", "s", "LSD map-stagnation time (eq. 11–12; NaN without an agent)"),
    ("termination", "", "the episode's termination reason on the last row, else empty"),
)
"""``(name, unit, meaning)`` of every trace column, in file order."""

COLUMN_NAMES: tuple[str, ...] = tuple(name for name, _, _ in COLUMNS)
TEXT_COLUMNS = ("reward_branch", "termination")
"""Columns holding text; every other column is ``float64``."""
MAP_KEYS = ("grid_state", "grid_origin", "grid_resolution", "true_path", "estimated_path")
"""Final-map arrays a trace file may carry (the evaluation's episode arrays): ``(H, W) int8``
grid state, ``(2,)`` origin, ``(1,)`` resolution, ``(K, 3)`` true poses and ``(K', 3)`` the
backend's smoothed trajectory."""
META_KEY = "meta"
_REWARD_KEYS = ("reward", "reward_base", "reward_uncertainty", "path_penalty", "efficiency")
_LSD_KEYS = ("lsd_similarity", "lsd_counter", "lsd_stagnant_time")


class CompletenessMeter:
    """:meth:`ExplorationRun.completeness` per step at a fraction of its cost.

    The world's free cell centres are binned once per grid geometry (origin, shape,
    resolution) into a count image; completeness is then the count under the observed (or
    free) mask over the number of free cells — the same integers, so the same float.
    """

    def __init__(self, run: Any) -> None:
        world = run.world
        rows, cols = np.nonzero(world.free_mask)
        self._centres = world.cell_to_world(np.stack((rows, cols), axis=-1))
        self._n = float(self._centres.shape[0])
        self._mode = run.config.metrics.completeness
        self._key: tuple[Any, ...] | None = None
        self._counts = np.zeros((0, 0), dtype=np.int64)
        self._box: tuple[slice, slice] = (slice(0, 0), slice(0, 0))

    def __call__(self, grid: Any) -> float:
        """Completeness of ``grid`` (the run's SLAM grid), in [0, 1]."""
        key = (float(grid.origin[0]), float(grid.origin[1]), grid.shape, grid.resolution)
        if key != self._key:
            h, w = grid.shape
            rc = grid.world_to_cell(self._centres)
            inside = (rc[:, 0] >= 0) & (rc[:, 0] < h) & (rc[:, 1] >= 0) & (rc[:, 1] < w)
            rc = rc[inside]
            # only the cells under the world's free region can count: crop to their box
            if len(rc):
                r0, c0 = rc.min(axis=0)
                r1, c1 = rc.max(axis=0) + 1
            else:
                r0 = c0 = r1 = c1 = 0
            self._box = (slice(int(r0), int(r1)), slice(int(c0), int(c1)))
            flat = (rc[:, 0] - r0) * (c1 - c0) + (rc[:, 1] - c0)
            self._counts = np.bincount(flat, minlength=(r1 - r0) * (c1 - c0)).reshape(
                r1 - r0, c1 - c0)
            self._key = key
        mask = grid.observed_mask() if self._mode == "observed" else grid.free_mask()
        return float(int(self._counts[mask[self._box]].sum())) / self._n


@dataclass
class Trace:
    """A loaded trace: its columns, what ran, and (when saved) the final map.

    Attributes:
        columns: column name → ``(K,)`` array (``float64``, text columns ``str``).
        meta: world, method, backend, seed, termination_reason, … as saved.
        final_map: :data:`MAP_KEYS` → arrays, empty when the file has none.
    """

    columns: dict[str, np.ndarray]
    meta: dict[str, Any] = field(default_factory=dict)
    final_map: dict[str, np.ndarray] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __len__(self) -> int:
        return int(self.columns["step"].shape[0])

    def arrays(self) -> dict[str, np.ndarray]:
        """Everything as one flat dict of arrays for ``numpy.savez`` (no pickles)."""
        out = dict(self.columns)
        out[META_KEY] = np.array(json.dumps(self.meta, sort_keys=True))
        out.update(self.final_map)
        return out

    def save(self, path: str | os.PathLike[str]) -> tuple[Path, Path]:
        """Write ``<path>.npz`` and ``<path>.csv`` atomically (``path`` without suffix, or
        ending in ``.npz``); return both paths."""
        stem = Path(path)
        if stem.suffix == ".npz":
            stem = stem.with_suffix("")
        npz, csv_path = stem.with_name(stem.name + ".npz"), stem.with_name(stem.name + ".csv")
        buffer = io.BytesIO()
        np.savez_compressed(buffer, **self.arrays())
        write_bytes(npz, buffer.getvalue())
        write_text(csv_path, self.to_csv())
        return npz, csv_path

    def to_csv(self) -> str:
        """The columns as CSV text: a header of :data:`COLUMN_NAMES`, floats round-trip."""
        out = io.StringIO()
        writer = csv.writer(out, lineterminator="\n")
        writer.writerow(COLUMN_NAMES)
        cols = [self.columns[name] for name in COLUMN_NAMES]
        for k in range(len(self)):
            writer.writerow([_cell(col[k]) for col in cols])
        return out.getvalue()


def _cell(value: Any) -> str:
    if isinstance(value, str | np.str_):
        return str(value)
    f = float(value)
    if math.isnan(f):
        return ""
    return str(int(f)) if f.is_integer() and abs(f) < 2**53 else repr(f)


def read_trace(path: str | os.PathLike[str]) -> Trace:
    """Load a trace ``.npz`` (also an evaluation episode file, which is one), never
    unpickling.

    Raises:
        DataFormatError: naming the file, when it is not an ``.npz`` or lacks trace columns.
    """
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except FileNotFoundError:
        raise DataFormatError(f"{path}: no such trace file") from None
    except Exception as err:  # a truncated zip, object arrays, not an npz: numpy raises many
        raise DataFormatError(f"{path}: not a readable trace .npz ({type(err).__name__})"
                              ) from None
    missing = [name for name in COLUMN_NAMES if name not in arrays]
    if missing:
        raise DataFormatError(f"{path}: not a pulslam trace (lacks {', '.join(missing[:4])}"
                              f"{'…' if len(missing) > 4 else ''}); traces are written by "
                              "explore, evaluate and TraceRecorder")
    try:
        meta = json.loads(str(arrays[META_KEY])) if META_KEY in arrays else {}
    except json.JSONDecodeError:
        raise DataFormatError(f"{path}: its '{META_KEY}' entry is not JSON") from None
    columns = {name: arrays[name] for name in COLUMN_NAMES}
    return Trace(columns, meta if isinstance(meta, dict) else {},
                 {k: arrays[k] for k in MAP_KEYS if k in arrays})


class EpisodeTrace:
    """Records one episode of an :class:`~pulslam.run.ExplorationRun`, row by row.

    Args:
        run: the run, already reset.
        agent: the :class:`~pulslam.agent.Agent` acting in the run, if any: its LSD state
            fills the LSD columns and its reward kind and constants the reward columns.
            Without one, the reward columns hold what ``config.reward`` (PUR by default)
            would pay for each step, and the LSD columns are NaN.
        meta: what ran (world, method, seed, …), saved with the trace.
    """

    def __init__(self, run: Any, agent: Any = None, meta: dict[str, Any] | None = None) -> None:
        self.run = run
        self.agent = agent
        self.meta: dict[str, Any] = dict(meta or {})
        self._meter = CompletenessMeter(run)
        cfg = agent.config if agent is not None else run.config
        self._reward_kind = agent.reward_kind if agent is not None else cfg.reward.kind
        self._reward_cfg = cfg.reward
        self._penalised = frozenset(cfg.reward.penalised_terminations)
        self._free_area = float(run.world.free_area)
        self._rows: list[list[Any]] = []
        self._reason = ""

    def record(self, command: Any = None, action: int | None = None,
               agent_saw_it: bool = True, info: dict[str, Any] | None = None) -> None:
        """Append the row of the run's latest report with the command chosen in it.

        Args:
            command: ``(v, ω)`` chosen in this state, ``None`` when the episode ends here.
            action: the discrete action behind ``command``, if any.
            agent_saw_it: whether the agent already processed this report (its LSD state is
                this row's); ``False`` leaves the LSD columns NaN.
            info: an :class:`~pulslam.agent.Agent` ``info`` dict of this step; its reward
                terms and LSD state are used as given.
        """
        report = self.run.last
        est = report.estimate
        cov = np.asarray(est.covariance, dtype=np.float64)
        tp, ep = report.true_pose, est.pose
        grid = self.run.grid
        v, w = (math.nan, math.nan) if command is None else (float(command[0]),
                                                              float(command[1]))
        row: list[Any] = [
            report.step, report.time, tp[0], tp[1], tp[2], ep[0], ep[1], ep[2],
            cov[0, 0], cov[0, 1], cov[0, 2], cov[1, 1], cov[1, 2], cov[2, 2],
            report.d_opt, grid.known_area, report.coverage, self._meter(grid),
            report.delta_area, report.distance, self.run.path_length, float(report.collided),
            est.loop_closures, v, w, -1 if action is None else int(action),
        ]
        row += self._reward(report, info)
        row += self._lsd(agent_saw_it, info)
        row.append("")
        self._rows.append(row)

    def set_command(self, command: Any, action: int | None = None) -> None:
        """Fill the command of the latest row (for callers that learn it after the state)."""
        if not self._rows:
            raise InvalidArgumentError("EpisodeTrace.set_command() before any record()")
        i = COLUMN_NAMES.index("v")
        self._rows[-1][i:i + 3] = [float(command[0]), float(command[1]),
                                   -1 if action is None else int(action)]

    def _reward(self, report: Any, info: dict[str, Any] | None,
                penalised: bool = False) -> list[Any]:
        if report.step == 0:
            return [math.nan] * len(_REWARD_KEYS) + [""]
        if info is not None and "reward_base" in info:
            total = info.get("reward", info["reward_base"] + info["reward_uncertainty"]
                             - info["path_penalty"])
            return [float(total), *(float(info[k]) for k in _REWARD_KEYS[1:]),
                    str(info["reward_branch"])]
        from pulslam.reward import reward_from_config

        t = reward_from_config(self._reward_kind, report.delta_area, report.distance,
                               report.d_opt, penalised, self._reward_cfg)
        return [t.total, t.base, t.uncertainty, t.path_penalty, t.efficiency, t.branch]

    def _lsd(self, agent_saw_it: bool, info: dict[str, Any] | None) -> list[float]:
        if info is not None and "lsd_counter" in info:
            return [float(info[k]) for k in _LSD_KEYS]
        if self.agent is None or not agent_saw_it:
            return [math.nan] * len(_LSD_KEYS)
        lsd = self.agent.lsd
        return [float(lsd.lidar.similarity), float(lsd.lidar.counter),
                float(lsd.map.stagnant_time)]

    def finish(self, reason: str) -> None:
        """Mark the last row with the termination ``reason``; without an agent, re-score its
        reward with eq. 1's terminal branch when ``reason`` is penalised."""
        if not self._rows:
            raise InvalidArgumentError("EpisodeTrace.finish() before any record()")
        self._reason = str(reason)
        last = self._rows[-1]
        last[-1] = self._reason
        report = self.run.last
        if self.agent is None and report.step > 0 and self._reason in self._penalised:
            i = COLUMN_NAMES.index("reward")
            last[i:i + 6] = self._reward(report, None, penalised=True)

    def trace(self, final_map: bool = True) -> Trace:
        """The rows so far as a :class:`Trace` (with the run's final map unless told not)."""
        columns: dict[str, np.ndarray] = {}
        for i, name in enumerate(COLUMN_NAMES):
            values = [r[i] for r in self._rows]
            columns[name] = (np.array(values, dtype=str) if name in TEXT_COLUMNS
                             else np.array(values, dtype=np.float64))
        meta = {**self.meta, "termination_reason": self._reason,
                "world_free_area": self._free_area, "dt": float(self.run.dt)}
        maps = final_map_arrays(self.run) if final_map else {}
        return Trace(columns, meta, maps)


def final_map_arrays(run: Any) -> dict[str, np.ndarray]:
    """The :data:`MAP_KEYS` arrays of a run's final state (the smoothed trajectory when the
    backend has one, else the online estimates)."""
    grid = run.grid
    smoothed = getattr(run.backend, "trajectory", None)
    est = np.asarray(smoothed(), dtype=np.float64) if callable(smoothed) else np.zeros((0, 3))
    if est.size == 0:
        est = run.estimated_path
    return {
        "grid_state": grid.state(),
        "grid_origin": np.asarray(grid.origin, dtype=np.float64),
        "grid_resolution": np.array([grid.resolution], dtype=np.float64),
        "true_path": run.true_path,
        "estimated_path": est,
    }


class TraceRecorder(gym.Wrapper):  # type: ignore[type-arg]
    """Records a trace of every episode of a :class:`pulslam.env.ExplorationEnv`.

    Args:
        env: the environment (possibly wrapped, e.g. by ``TimeLimit``).
        folder: when given, each finished episode is saved as
            ``folder/episode_<n>.npz`` + ``.csv`` (``n`` from 0).
        final_map: also save the final map arrays with each trace.

    Attributes:
        traces: the finished episodes' :class:`Trace` objects (kept only without a folder).
        current: the :class:`EpisodeTrace` of the running episode.
    """

    def __init__(self, env: gym.Env, folder: str | os.PathLike[str] | None = None,  # type: ignore[type-arg]
                 final_map: bool = True) -> None:
        super().__init__(env)
        self.folder = None if folder is None else Path(folder)
        self.final_map = bool(final_map)
        self.traces: list[Trace] = []
        self.current: EpisodeTrace | None = None
        self.episodes = 0

    def reset(self, **kwargs: Any) -> Any:
        """Reset the env and start a new trace (an unfinished one is dropped)."""
        obs, info = self.env.reset(**kwargs)
        base = self.env.unwrapped
        self.current = EpisodeTrace(base.run, base.agent, meta={
            "world": str(info.get("world", base.world.name)), "method": "env",
            "seed": kwargs.get("seed"), "backend": base.run.backend_name})
        self.current.record(info=info)
        return obs, info

    def step(self, action: Any) -> Any:
        """Step the env; the action fills the previous row, the new state appends one."""
        trace = self.current
        if trace is None:
            raise InvalidArgumentError("TraceRecorder.step() called before reset()")
        base = self.env.unwrapped
        v, w = base.agent.command(action)  # deterministic; env.step asks it again
        trace.set_command((v, w), int(action))
        obs, reward, terminated, truncated, info = self.env.step(action)
        trace.record(info={**info, "reward": float(reward)})
        if terminated or truncated:
            reason = info.get("termination_reason") or ("time_limit" if truncated else "")
            trace.finish(str(reason))
            self._save(trace)
        return obs, reward, terminated, truncated, info

    def _save(self, trace: EpisodeTrace) -> None:
        done = trace.trace(final_map=self.final_map)
        if self.folder is None:
            self.traces.append(done)
        else:
            done.save(self.folder / f"episode_{self.episodes:04d}")
        self.episodes += 1
        self.current = None

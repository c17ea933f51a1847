"""What an evaluation runs: methods, the spec, per-trial seeds and start poses, the task list.

Seeds: trial ``i`` of an evaluation with base seed ``S`` has seed ``S + i`` in every world and
for every method, and an episode's seed alone picks its start pose among the world's start
poses (:func:`trial_start`). ``pulslam explore --seed S+i`` therefore replays that trial
exactly; ``episodes.csv`` records the seed and the full command of each row.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pulslam.errors import InvalidArgumentError, UnknownNameError

METHODS: dict[str, tuple[str, str | None]] = {
    "frontier": ("frontier", None),
    "rrt": ("rrt", None),
    "dasl": ("policy", "dasl"),
    "dasl-env1": ("policy", "baseline"),
    "pul": ("policy", "pul"),
    "pul-env1": ("policy", "full"),
    "oracle": ("oracle", None),
}
"""Evaluation method → (registered explorer, shipped policy name or ``None``)."""

METHOD_LABELS = {"frontier": "Frontier", "rrt": "RRT", "dasl": "DA-SLAM", "pul": "Ours (PUL)",
                 "pul-env1": "PUL, env1 (paper obs.)", "dasl-env1": "DA-SLAM, env1 (paper obs.)",
                 "oracle": "Oracle (lower bound)"}


@dataclass(frozen=True)
class EvalSpec:
    """What an evaluation runs; equal specs write identical tables.

    Attributes:
        worlds: built-in world names or map files.
        methods: keys of :data:`METHODS` or registered explorer names (plugins too).
        trials: trials per world × method (≥ 1).
        seed: base seed (≥ 0); trial ``i`` has seed ``seed + i`` (:func:`trial_seed`).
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
        """Raise a clear error (naming the attribute) for an empty or unknown world/method
        list or a bad number."""
        if not self.worlds:
            raise InvalidArgumentError("worlds: give at least one world")
        if not self.methods:
            raise InvalidArgumentError("methods: give at least one method")
        from pulslam.explore.base import explorer_names

        for method in self.methods:
            if method not in METHODS and method not in explorer_names():  # plugins too
                known = sorted(set(METHODS) | set(explorer_names()))
                raise UnknownNameError(
                    f"unknown method {method!r}; known methods: {', '.join(known)}"
                )
        if len(set(self.methods)) != len(self.methods):
            raise InvalidArgumentError(f"methods: names must not repeat, got {list(self.methods)}")
        if len(set(self.worlds)) != len(self.worlds):
            raise InvalidArgumentError(f"worlds: names must not repeat, got {list(self.worlds)}")
        if not _is_int(self.trials) or self.trials < 1:
            raise InvalidArgumentError(f"trials: must be an integer of at least 1, "
                                       f"got {self.trials!r}")
        if not _is_int(self.seed) or not 0 <= self.seed <= SEED_MAX - (self.trials - 1):
            raise InvalidArgumentError(f"seed: must be an integer from 0 to "
                                       f"2**63 - {self.trials} (trial seeds are seed + trial), "
                                       f"got {self.seed!r}")
        if isinstance(self.max_time, bool) or not (
            isinstance(self.max_time, int | float) and self.max_time > 0
            and math.isfinite(self.max_time)
        ):
            raise InvalidArgumentError(f"max_time: must be a positive finite number of "
                                       f"seconds, got {self.max_time!r}")
        for key in self.policy_paths:
            if key not in ("pul", "dasl"):
                raise InvalidArgumentError(f"policy_paths: an override for {key!r}; only pul "
                                           "and dasl take a policy")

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


def _is_int(value: Any) -> bool:
    return isinstance(value, int | np.integer) and not isinstance(value, bool)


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


SEED_MAX = 2**63 - 1
"""Largest episode seed."""

SEED_RULE = "seed+trial"
"""How trial seeds follow from the base seed (recorded in ``run.json``): trial ``i`` has seed
``seed + i``. A results folder made under another rule is refused, not mixed."""


def trial_seed(base_seed: int, trial: int) -> int:
    """Seed of trial ``trial`` of an evaluation with base seed ``base_seed``: their sum.

    Every world and every method of the trial use it, and ``pulslam explore --seed`` with
    this value replays the trial.
    """
    return int(base_seed) + int(trial)


def trial_start(world: Any, seed: int) -> np.ndarray:
    """Start pose of an episode with ``seed``: the world's start pose ``seed mod K`` (K start
    poses), so the seed alone decides it and ``explore --seed`` meets the same start."""
    starts = np.asarray(world.start_poses, dtype=np.float64).reshape(-1, 3)
    return starts[int(seed) % len(starts)].copy()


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
                        seed=trial_seed(spec.seed, trial),
                        backend=spec.backend,
                        max_time=spec.max_time,
                        config_path=spec.config_path,
                        overrides=tuple(spec.overrides),
                        model=model,
                    )
                )
    return tasks


def explore_command(
    world: str,
    method: str,
    seed: int,
    max_time: float,
    backend: str,
    out: str,
    policy: str | None = None,
    config_path: str | None = None,
    overrides: tuple[str, ...] = (),
    start: Any = None,
) -> str:
    """The ``pulslam explore`` command line of one episode (shell-quoted).

    ``start`` (x, y, θ) is written only when given; without it the seed picks the start pose
    (:func:`trial_start`).
    """
    import shlex

    args = ["pulslam", "explore", "--world", world, "--method", method, "--seed", str(seed),
            "--max-time", repr(float(max_time)), "--backend", backend]
    if policy is not None:
        args += ["--policy", policy]
    if start is not None:
        args += ["--start", ",".join(repr(float(v)) for v in start)]
    if config_path is not None:
        args += ["--config", config_path]
    for override in overrides:
        args += ["--set", override]
    return shlex.join([*args, "--out", out])


def replay_command(task: TrialTask) -> str:
    """The ``pulslam explore`` command that replays ``task`` exactly (same numbers), writing to
    ``replays/<world>-<method>-<trial>``. Paths appear as the evaluation was given them."""
    shipped = METHODS.get(task.method, ("", None))[1]
    return explore_command(
        task.world, task.method, task.seed, task.max_time, task.backend,
        out=f"replays/{world_slug(task.world)}-{task.method}-{task.trial:03d}",
        policy=task.model if task.model != shipped else None,
        config_path=task.config_path, overrides=task.overrides,
    )


def world_slug(world: str) -> str:
    """A short label for a world given by name or path (its file stem)."""
    if world.startswith("generated:"):  # generated:rooms/17 → generated-rooms-17 (unique)
        return world.replace(":", "-").replace("/", "-")
    return Path(world).stem if ("/" in world or world.endswith((".yaml", ".yml"))) else world


def world_labels(worlds: tuple[str, ...] | list[str]) -> dict[str, str]:
    """A distinct label per world: folder and figure names, and the table's ``Env`` column.

    A world's label is its :func:`world_slug`; worlds whose slugs collide (``A/w.yaml`` and
    ``B/w.yaml``) get the slug plus 8 hex digits of the CRC-32 of the name as given, so two
    worlds never share episode files or figures.
    """
    slugs = {w: world_slug(w) for w in worlds}
    counts: dict[str, int] = {}
    for slug in slugs.values():
        counts[slug] = counts.get(slug, 0) + 1
    labels = {w: s if counts[s] == 1 else f"{s}-{zlib.crc32(w.encode()):08x}"
              for w, s in slugs.items()}
    taken = set()
    for world, label in labels.items():  # a plain slug equal to a suffixed label: vanishing
        if label in taken:
            raise InvalidArgumentError(f"worlds: {world!r} cannot get a distinct label")
        taken.add(label)
    return labels

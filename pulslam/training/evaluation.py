"""Greedy evaluation during training and the best model it selects.

PPO trains a *stochastic* policy, but explorers and the paper's evaluation run it greedily
(the most probable action). The two can behave very differently: a policy whose sampled
weaving steers it around obstacles may drive straight into one when its most probable action
is taken every step. :class:`GreedyEvalCallback` therefore runs, every ``train.eval_every``
env steps (at rollout starts, like checkpoints), ``train.eval_episodes`` greedy episodes of
the current policy in the training world from the world's own start pose (whatever
``env.start`` training uses) with fixed seeds ``EVAL_SEED_BASE + k``, so successive
evaluations compare like with like. Each evaluation is a row of ``DIR/evaluations.csv``; the
best one so far is kept as ``DIR/best_model.zip`` + ``best_model.json``.

"Best" ranks, in order: fewer collisions, higher mean map completeness (``metrics
.completeness``), later timestep (ties keep the newer policy). An episode ends as in
training (collision, LSD, the episode step limit) or after ``train.eval_max_steps`` steps.

A resumed run keeps the rows up to its checkpoint; after a hard kill between an evaluation and
the next checkpoint, ``best_model.zip`` may still hold the model of a dropped row until a new
evaluation beats the kept ones.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from pulslam.atomic import write_json, write_text, write_with

EVALUATIONS_FILE = "evaluations.csv"
BEST_MODEL = "best_model.zip"
BEST_META = "best_model.json"
EVAL_SEED_BASE = 1_000_000
"""Seeds of evaluation episodes (``EVAL_SEED_BASE + k``), apart from training seeds."""


@dataclass(frozen=True)
class EvaluationRow:
    """One greedy evaluation: ``episodes`` episodes of the policy at ``timestep``."""

    timestep: int
    episodes: int
    mean_completeness: float
    min_completeness: float
    collisions: int
    mean_steps: float
    reasons: str
    best: bool

    def score(self) -> tuple[float, float, int]:
        """Sort key: fewer collisions, then higher mean completeness, then later."""
        return (-float(self.collisions), self.mean_completeness, self.timestep)


def greedy_episode(env: Any, policy: Any, seed: int, max_steps: int) -> tuple[float, str, int]:
    """Run one greedy episode; return (completeness, end reason, steps).

    ``completeness`` is ``env.run.completeness()`` when the env is an
    :class:`~pulslam.env.ExplorationEnv`, else the last ``info["coverage"]``.
    """
    obs, info = env.reset(seed=seed)
    reason = "max_steps"
    steps = 0
    for steps in range(1, max_steps + 1):  # noqa: B007 (steps is used after the loop)
        action, _ = policy.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(int(np.asarray(action).reshape(-1)[0]))
        if terminated or truncated:
            reason = str(info.get("termination_reason") or ("time_limit" if truncated else "done"))
            break
    run = getattr(env.unwrapped, "run", None)
    completeness = float(run.completeness()) if run is not None else float(info["coverage"])
    return completeness, reason, steps


class GreedyEvalCallback(BaseCallback):
    """Evaluate the policy greedily every ``every`` env steps and keep the best model.

    Args:
        run_dir: the run folder (``evaluations.csv``, ``best_model.zip``/``.json`` go there).
        make_env: builds the (unwrapped) evaluation env; called once, at training start.
        every: env steps between evaluations (``> 0``).
        episodes: greedy episodes per evaluation.
        max_steps: step cap of one evaluation episode.
        info: metadata stored with the best model (called at save time).
    """

    def __init__(
        self,
        run_dir: Path,
        make_env: Callable[[], Any],
        every: int,
        episodes: int,
        max_steps: int,
        info: Callable[[], dict[str, Any]],
    ) -> None:
        super().__init__(verbose=0)
        self.run_dir = run_dir
        self.make_env = make_env
        self.every = every
        self.episodes = episodes
        self.max_steps = max_steps
        self.info = info
        self.rows: list[EvaluationRow] = []  # read at training start (a resume keeps some)
        self.last_evaluated = 0
        self._env: Any = None

    def _on_training_start(self) -> None:
        self._env = self.make_env()
        # a resumed run keeps its rows up to the checkpoint it restarts from
        start = int(self.model.num_timesteps)
        self.rows = [r for r in read_evaluations(self.run_dir) if r.timestep <= start]
        self.last_evaluated = self.rows[-1].timestep if self.rows else start

    def _on_rollout_start(self) -> None:
        if int(self.model.num_timesteps) - self.last_evaluated >= self.every:
            self.evaluate()

    def _on_step(self) -> bool:
        return True

    def _on_training_end(self) -> None:
        if self.rows and self.rows[-1].timestep == int(self.model.num_timesteps):
            return
        self.evaluate()

    def evaluate(self) -> EvaluationRow:
        """Run the greedy episodes now, append a row and update the best model."""
        if self._env is None:
            self._env = self.make_env()
        results = [greedy_episode(self._env, self.model, EVAL_SEED_BASE + k, self.max_steps)
                   for k in range(self.episodes)]
        completeness = [c for c, _, _ in results]
        reasons = [r for _, r, _ in results]
        row = EvaluationRow(
            timestep=int(self.model.num_timesteps),
            episodes=len(results),
            mean_completeness=float(np.mean(completeness)),
            min_completeness=float(np.min(completeness)),
            collisions=sum(r == "collision" for r in reasons),
            mean_steps=float(np.mean([s for _, _, s in results])),
            reasons=";".join(reasons),
            best=False,
        )
        best = max(self.rows, key=EvaluationRow.score) if self.rows else None
        if best is None or row.score() > best.score():
            row = EvaluationRow(**dict(asdict(row), best=True))
            self._save_best(row)
        self.rows.append(row)
        write_text(self.run_dir / EVALUATIONS_FILE, format_evaluations(self.rows))
        self.last_evaluated = row.timestep
        self.logger.record("eval/mean_completeness", row.mean_completeness)
        self.logger.record("eval/collisions", row.collisions)
        return row

    def _save_best(self, row: EvaluationRow) -> None:
        write_with(self.run_dir / BEST_MODEL, lambda tmp: self.model.save(tmp))
        write_json(self.run_dir / BEST_META, dict(self.info(), evaluation=asdict(row),
                                                  model=BEST_MODEL))


def format_evaluations(rows: list[EvaluationRow]) -> str:
    """``evaluations.csv`` text for ``rows``."""
    out = io.StringIO()
    names = [f.name for f in fields(EvaluationRow)]
    writer = csv.DictWriter(out, fieldnames=names, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow(asdict(row))
    return out.getvalue()


def read_evaluations(run_dir: Path) -> list[EvaluationRow]:
    """The rows of ``run_dir/evaluations.csv`` (empty if there is none)."""
    path = Path(run_dir) / EVALUATIONS_FILE
    if not path.is_file():
        return []
    rows = []
    with path.open(newline="") as fh:
        for raw in csv.DictReader(fh):
            rows.append(EvaluationRow(
                timestep=int(raw["timestep"]),
                episodes=int(raw["episodes"]),
                mean_completeness=float(raw["mean_completeness"]),
                min_completeness=float(raw["min_completeness"]),
                collisions=int(raw["collisions"]),
                mean_steps=float(raw["mean_steps"]),
                reasons=raw["reasons"],
                best=raw["best"] == "True",
            ))
    return rows

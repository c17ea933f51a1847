"""SB3 callbacks of a training run: per-episode CSV, periodic checkpoints, clean stop on Ctrl-C.

Checkpoints are taken at the *start* of a rollout: the policy has just been updated with every
step counted in ``num_timesteps``, so a resumed run trains on exactly the steps it counts. A
stop request (Ctrl-C) ends ``learn`` at the next env step; the partial rollout has not been
trained on, so the interrupt checkpoint is the state at the start of that rollout (the policy
and optimiser do not change while collecting), saved with that rollout-start timestep.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback

from pulslam.training.checkpoints import save_checkpoint
from pulslam.training.episodes import EpisodeRow, EpisodeWriter


@dataclass
class StopFlag:
    """Set by the SIGINT handler; checked by :class:`CheckpointCallback` every step."""

    requested: bool = False


class EpisodeCsvCallback(BaseCallback):
    """Write one CSV row per finished episode and log its statistics to TensorBoard.

    Reads ``info["episode_stats"]`` (added by :class:`~pulslam.training.envs.EpisodeStats`)
    from the infos of the envs whose episode ended on this step. TensorBoard scalars
    ``episode/{coverage,path_length,sim_time,reward}`` are means over the rollout.
    """

    def __init__(self, writer: EpisodeWriter, variant: str, seed: int) -> None:
        super().__init__(verbose=0)
        self.writer = writer
        self.variant = variant
        self.seed = seed

    def _on_step(self) -> bool:
        dones = self.locals.get("dones")
        infos = self.locals.get("infos")
        if dones is None or infos is None:
            return True
        for index, (done, info) in enumerate(zip(dones, infos, strict=True)):
            stats = info.get("episode_stats") if done else None
            if not stats:
                continue
            row = EpisodeRow(
                variant=self.variant,
                seed=self.seed,
                episode=self.writer.episodes + 1,
                env=index,
                timestep=int(self.num_timesteps),
                steps=int(stats["steps"]),
                sim_time=float(stats["sim_time"]),
                path_length=float(stats["path_length"]),
                coverage=float(stats["coverage"]),
                reward=float(stats["reward"]),
                termination_reason=str(stats["termination_reason"]),
            )
            self.writer.write(row)
            for key in ("coverage", "path_length", "sim_time", "reward"):
                self.logger.record_mean(f"episode/{key}", getattr(row, key))
        return True


class CheckpointCallback(BaseCallback):
    """Checkpoint every ``every`` env steps (at rollout starts); stop when ``flag`` is set.

    Args:
        run_dir: the run folder (checkpoints go to ``run_dir/checkpoints``).
        every: env steps between checkpoints.
        keep: checkpoints kept on disk.
        info: returns the metadata stored with each checkpoint (called at save time).
        flag: stop request, checked every step.
    """

    def __init__(
        self,
        run_dir: Path,
        every: int,
        keep: int,
        info: Callable[[], dict[str, Any]],
        flag: StopFlag,
    ) -> None:
        super().__init__(verbose=0)
        self.run_dir = run_dir
        self.every = every
        self.keep = keep
        self.info = info
        self.flag = flag
        self.last_saved = -1
        self.rollout_start_timestep = 0
        self.rollout_start_info: dict[str, Any] = {}
        self.saved: list[Path] = []

    def _on_training_start(self) -> None:
        self.last_saved = int(self.model.num_timesteps)
        self.rollout_start_timestep = int(self.model.num_timesteps)

    def _on_rollout_start(self) -> None:
        self.rollout_start_timestep = int(self.model.num_timesteps)
        self.rollout_start_info = self.info()
        if self.rollout_start_timestep - self.last_saved >= self.every:
            self.save()

    def _on_step(self) -> bool:
        return not self.flag.requested

    def save(self) -> Path:
        """Checkpoint now (at the current ``num_timesteps``)."""
        path = save_checkpoint(self.model, self.run_dir, self.info(), self.keep)
        self.last_saved = int(self.model.num_timesteps)
        self.saved.append(path)
        return path

    def save_interrupted(self) -> Path:
        """Checkpoint the state of the last rollout start (see the module notes)."""
        model = self.model
        counted = int(model.num_timesteps)
        model.num_timesteps = self.rollout_start_timestep
        try:
            info = dict(self.rollout_start_info or self.info(), interrupted=True)
            path = save_checkpoint(model, self.run_dir, info, self.keep)
        finally:
            model.num_timesteps = counted
        self.saved.append(path)
        return path


def scheduled_ent_coef(start: float, final: float, timestep: int, total: int) -> float:
    """Entropy coefficient of the ``linear`` schedule at ``timestep`` of ``total``.

    ``start`` at step 0, ``final`` from ``total`` on, linear in between.
    """
    fraction = min(max(timestep / total, 0.0), 1.0) if total > 0 else 1.0
    return start + (final - start) * fraction


class EntropyScheduleCallback(BaseCallback):
    """Set PPO's ``ent_coef`` before each update (``train.ent_coef_schedule = linear``).

    SB3 takes a schedule for the learning rate and the clip range but only a constant entropy
    coefficient; PPO reads ``model.ent_coef`` in every update, so setting it at the end of
    each rollout (just before the update that uses it) gives a schedule. The value depends
    only on ``num_timesteps``, so a resumed run follows the same schedule.
    """

    def __init__(self, start: float, final: float, total: int) -> None:
        super().__init__(verbose=0)
        self.start = start
        self.final = final
        self.total = total

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        value = scheduled_ent_coef(self.start, self.final, int(self.model.num_timesteps),
                                   self.total)
        self.model.ent_coef = value
        self.logger.record("train/ent_coef", value)

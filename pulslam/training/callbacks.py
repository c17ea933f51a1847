"""SB3 callbacks of a training run: per-episode CSV, periodic checkpoints, clean stop on Ctrl-C.

Checkpoints are taken at the *start* of a rollout: the policy has just been updated with every
step counted in ``num_timesteps``, so a resumed run trains on exactly the steps it counts.

A stop request (Ctrl-C) takes effect *before* the next env step (:class:`StopBeforeStep`):
every step taken so far is in the rollout buffer. :func:`train_partial_rollout` then runs the
PPO update on that shorter rollout, so the interrupt checkpoint holds a policy trained on
exactly the steps it counts, at the step training was stopped, not at the last rollout start.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnvWrapper

from pulslam.training.checkpoints import save_checkpoint
from pulslam.training.episodes import EpisodeRow, EpisodeWriter


@dataclass
class StopFlag:
    """Set by the SIGINT handler; checked by :class:`StopBeforeStep` before every env step."""

    requested: bool = False


@contextmanager
def sigint_requests_stop(flag: StopFlag) -> Iterator[None]:
    """While active, the first Ctrl-C sets ``flag``; a second one raises KeyboardInterrupt."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        if flag.requested:
            raise KeyboardInterrupt
        flag.requested = True

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


class StopRequested(Exception):
    """Raised by :class:`StopBeforeStep` to end ``learn`` between two env steps."""


class StopBeforeStep(VecEnvWrapper):
    """A vectorised env that raises :class:`StopRequested` instead of stepping once ``flag``
    is set, so ``learn`` stops with every step taken already in the rollout buffer."""

    def __init__(self, venv: Any, flag: StopFlag) -> None:
        super().__init__(venv)
        self.flag = flag

    def step_async(self, actions: Any) -> None:
        """Start a step, or raise :class:`StopRequested` if a stop was requested."""
        if self.flag.requested:
            raise StopRequested
        self.venv.step_async(actions)

    def step_wait(self) -> Any:
        """Finish the step started by :meth:`step_async`."""
        return self.venv.step_wait()

    def reset(self) -> Any:
        """Reset every env."""
        return self.venv.reset()


def train_partial_rollout(model: Any) -> int:
    """Run PPO's update on the steps collected since the last rollout start; return them.

    After a :class:`StopRequested` the buffer holds ``pos`` complete steps per env (the
    transitions, values and log-probabilities of a normal rollout); it is cut to them, the
    returns and advantages are computed with the value of the latest observation, and
    ``model.train()`` runs as at the end of a full rollout (smaller minibatch count).
    """
    import torch
    from stable_baselines3.common.utils import obs_as_tensor

    buffer = model.rollout_buffer
    steps = int(buffer.pos)
    if steps == 0:
        return 0
    for name in ("actions", "rewards", "returns", "episode_starts", "values", "log_probs",
                 "advantages"):
        setattr(buffer, name, getattr(buffer, name)[:steps])
    if isinstance(buffer.observations, dict):
        buffer.observations = {k: v[:steps] for k, v in buffer.observations.items()}
    else:
        buffer.observations = buffer.observations[:steps]
    buffer.buffer_size = steps
    with torch.no_grad():
        last_values = model.policy.predict_values(obs_as_tensor(model._last_obs, model.device))
    buffer.compute_returns_and_advantage(last_values=last_values,
                                         dones=model._last_episode_starts)
    buffer.full = True
    model.train()
    model.logger.dump(step=int(model.num_timesteps))
    return steps * int(buffer.n_envs)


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
    """Checkpoint every ``every`` env steps (at rollout starts).

    Args:
        run_dir: the run folder (checkpoints go to ``run_dir/checkpoints``).
        every: env steps between checkpoints.
        keep: checkpoints kept on disk.
        info: returns the metadata stored with each checkpoint (called at save time).
        flag: the stop request (``interrupted`` is recorded in checkpoints saved after it).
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
        self.saved: list[Path] = []

    def _on_training_start(self) -> None:
        self.last_saved = int(self.model.num_timesteps)

    def _on_rollout_start(self) -> None:
        if int(self.model.num_timesteps) - self.last_saved >= self.every:
            self.save()

    def _on_step(self) -> bool:
        return True  # a stop is taken before the next env step (StopBeforeStep)

    def save(self) -> Path:
        """Checkpoint now (at the current ``num_timesteps``)."""
        info = dict(self.info(), interrupted=True) if self.flag.requested else self.info()
        path = save_checkpoint(self.model, self.run_dir, info, self.keep)
        self.last_saved = int(self.model.num_timesteps)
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

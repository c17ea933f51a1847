"""Training environments: ``ExplorationEnv`` + time limit + per-episode statistics, vectorised.

Each worker builds ``ExplorationEnv(world, backend, reward, lsd, …, config)`` wrapped in

1. ``gymnasium.wrappers.TimeLimit`` (``env.max_episode_steps``, Table 1: 5,000),
2. :class:`EpisodeStats`, which adds an ``"episode_stats"`` dict to the info of the step that
   ends an episode (steps, simulated time, path length, final coverage, return, reason),
3. SB3's ``Monitor`` (feeds ``rollout/ep_rew_mean`` / ``ep_len_mean`` in TensorBoard).

Workers ignore SIGINT: Ctrl-C is handled once, in the training process, which stops at the
next step and writes a checkpoint (the workers would otherwise die mid-step).
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, SupportsFloat

import gymnasium as gym

from pulslam.config import PulslamConfig
from pulslam.errors import InvalidArgumentError

TIME_LIMIT = "time_limit"
"""Termination reason of an episode cut by the ``TimeLimit`` (truncation)."""

EnvFactory = Callable[..., gym.Env]


class EpisodeStats(gym.Wrapper):
    """Accumulate one episode's statistics; report them in the final step's info.

    ``info["episode_stats"]`` on the step with ``terminated or truncated``::

        steps            int, env steps of the episode
        sim_time         float, s: ``info["time"]`` at the end (else ``steps · dt`` of the env)
        path_length      float, m: sum of the per-step distance ``info["distance"]``
        coverage         float in [0, 1]: ``info["coverage"]`` at the end
        reward           float: undiscounted return
        termination_reason  str: ``info["termination_reason"]``, or ``"time_limit"`` when the
                         episode was truncated, ``"unknown"`` if the env gives none
    """

    def __init__(self, env: gym.Env, dt: float | None = None) -> None:
        super().__init__(env)
        self._dt = dt
        self._reset_counters()

    def _reset_counters(self) -> None:
        self.steps = 0
        self.sim_time = 0.0
        self.path_length = 0.0
        self.total_reward = 0.0

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        """Reset the env and the counters."""
        self._reset_counters()
        return self.env.reset(**kwargs)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        """Step the env; add ``episode_stats`` to the info when the episode ends."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.steps += 1
        self.total_reward += float(reward)
        self.path_length += float(info.get("distance", 0.0))
        self.sim_time += self._dt if self._dt is not None else 0.0
        if terminated or truncated:
            reason = info.get("termination_reason")
            if not terminated and truncated:
                reason = TIME_LIMIT
            info = dict(info)
            info["episode_stats"] = {
                "steps": self.steps,
                "sim_time": float(info.get("time", self.sim_time)),
                "path_length": self.path_length,
                "coverage": float(info.get("coverage", float("nan"))),
                "reward": self.total_reward,
                "termination_reason": str(reason) if reason else "unknown",
                "world": str(info.get("world", "")),
            }
        return obs, reward, terminated, truncated, info


@dataclass(frozen=True)
class EnvSpec:
    """Everything a worker needs to build one training environment (picklable)."""

    world: str
    backend: str
    config: PulslamConfig
    factory: EnvFactory | None = None
    """Env class or callable with ``ExplorationEnv``'s signature; ``None`` = ``ExplorationEnv``."""


def build_env(spec: EnvSpec) -> gym.Env:
    """One wrapped training env (see the module notes); seeding happens at ``reset``."""
    from stable_baselines3.common.monitor import Monitor

    factory = spec.factory
    if factory is None:
        from pulslam.env import ExplorationEnv

        factory = ExplorationEnv
    cfg = spec.config
    env = factory(
        world=spec.world,
        backend=spec.backend,
        reward=cfg.reward.kind,
        lsd=cfg.lsd.enabled,
        n_beams=cfg.env.n_beams,
        beam_sampling=cfg.env.beam_sampling,
        config=cfg,
    )
    env = gym.wrappers.TimeLimit(env, max_episode_steps=cfg.env.max_episode_steps)
    env = EpisodeStats(env, dt=_env_dt(env))
    return Monitor(env)


def build_eval_env(spec: EnvSpec) -> gym.Env:
    """The env of greedy evaluations: the training env (or ``train.eval_world``) from the
    world's own start pose (``env.start = "world"``), ended by ``env.max_episode_steps``
    like training."""
    cfg = spec.config
    if cfg.env.start != "world":
        cfg = cfg.model_copy(update={"env": cfg.env.model_copy(update={"start": "world"})},
                             deep=True)
    world = spec.world if cfg.train.eval_world is None else cfg.train.eval_world
    return build_env(EnvSpec(world=world, backend=spec.backend, config=cfg,
                             factory=spec.factory))


def _env_dt(env: gym.Env) -> float | None:
    for name in ("dt", "control_dt"):
        value = getattr(env.unwrapped, name, None)
        if isinstance(value, (int, float)):
            return float(value)
    return None


def _worker_entry(spec: EnvSpec) -> gym.Env:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    return build_env(spec)


def make_vec_env(spec: EnvSpec, n_envs: int, start_method: str | None = None,
                 n_workers: int | None = None, rollout: str = "lockstep") -> Any:
    """``n_envs`` training envs stepped by ``n_workers`` processes (default: one per env, at
    most one per CPU core).

    One worker: every env in this process (``DummyVecEnv``; a subprocess would only add
    pickling). One env per worker: SB3's ``SubprocVecEnv``. Fewer workers than envs:
    :class:`~pulslam.training.worker_pool.WorkerPoolVecEnv`, which splits the envs into
    ``n_workers`` contiguous blocks, each stepped by one subprocess.
    The envs and their seeds are the same whatever ``n_workers``, so are the rollouts.
    ``start_method`` is the subprocesses' multiprocessing start method (default
    ``forkserver``). ``rollout="async"`` (``train.rollout``) needs envs that can be stepped
    one at a time, so it uses the pool even with one env per worker.
    """
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    from pulslam.training.worker_pool import WorkerPoolVecEnv

    workers = default_workers(n_envs) if n_workers is None else check_n_workers(n_workers, n_envs)
    if workers == 1:
        return DummyVecEnv([_bind_local(spec) for _ in range(n_envs)])
    fns = [_bind(spec) for _ in range(n_envs)]
    if workers == n_envs and rollout != "async":  # a little faster than blocks of one env
        return SubprocVecEnv(fns, start_method=start_method)
    return WorkerPoolVecEnv(fns, workers, start_method=start_method)


def check_n_workers(n_workers: int, n_envs: int) -> int:
    """``n_workers`` if it is a whole number from 1 to ``n_envs``, else a clear error."""
    if isinstance(n_workers, bool) or not isinstance(n_workers, int) or not (
            1 <= n_workers <= n_envs):
        raise InvalidArgumentError(
            f"n_workers must be a whole number from 1 to n_envs ({n_envs}), got {n_workers!r}")
    return n_workers


def default_workers(n_envs: int) -> int:
    """Worker processes by default: one per env, at most the CPU cores usable here."""
    return max(1, min(n_envs, usable_cores()))


def usable_cores() -> int:
    """CPU cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _bind_local(spec: EnvSpec) -> Callable[[], gym.Env]:
    def make() -> gym.Env:
        return build_env(spec)

    return make


def _bind(spec: EnvSpec) -> Callable[[], gym.Env]:
    def make() -> gym.Env:
        return _worker_entry(spec)

    return make

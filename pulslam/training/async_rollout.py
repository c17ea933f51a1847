"""PPO whose rollouts step every env on its own (``train.rollout: async``).

SB3's PPO collects a rollout in lock-step: all envs take step ``t``, then all take ``t + 1``.
Every vector step waits for the slowest env of that step (a SLAM keyframe with its scan match,
a guide replan, a world drawn at reset cost 10–50× a plain step), and the workers sit idle
while the main process computes the next actions. :class:`AsyncRolloutPPO` lets every env run
on its own instead. With a worker pool and the paper's network, each worker chooses its envs'
actions itself with a NumPy copy of the policy (:mod:`pulslam.training.numpy_policy`) and
streams the transitions back, so workers never wait for the main process
(:func:`~pulslam.training.worker_pool.actor_rollout`). Otherwise (one worker, or another
network) the main process answers each env as soon as its step is back.

Still PPO, still on-policy: the policy is fixed during a rollout, every env contributes
exactly ``n_steps`` consecutive transitions, and the buffer, returns and advantages are SB3's;
the update is SB3's algorithm and loss (:func:`~pulslam.training.ppo_update.ppo_update`).
What changes is how each action is *sampled*: from the env's own random stream (seeded by the
run's seed, the rollout's first timestep and the env's index) instead of torch's global one.
An env's actions depend on its own observations alone, so the rollout is the same whatever
order the envs' steps come back in and whatever the number of workers
(``tests/test_async_rollout.py``) — but it is not the lock-step rollout of the same seed,
whose actions come from another random stream.

Only discrete action spaces (the agent's); envs come from
:class:`~pulslam.training.worker_pool.WorkerPoolVecEnv` or, with one worker, a
``DummyVecEnv`` stepped in this process.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.buffers import DictRolloutBuffer, RolloutBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.utils import obs_as_tensor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecEnvWrapper

from pulslam.errors import ConfigError
from pulslam.training.callbacks import StopBeforeStep, StopFlag, StopRequested
from pulslam.training.numpy_policy import (
    NumpyActorCritic,
    act,
    env_stream,
    numpy_actor_critic,
    sample_category,
)
from pulslam.training.ppo_update import ppo_update
from pulslam.training.worker_pool import WorkerPoolVecEnv, bootstrapped_reward, step_single

Result = tuple[int, Any, float, bool, dict]
"""One env's step: ``(env index, obs, reward, done, info)``."""


class SingleEnvStepper(Protocol):
    """Steps one env at a time: start with :meth:`send_one`, collect with :meth:`receive_ready`."""

    def send_one(self, index: int, action: Any) -> None:
        """Start a step of env ``index``."""

    def receive_ready(self) -> list[Result]:
        """The results that have arrived, at least one."""


class LocalStepper:
    """A ``DummyVecEnv``'s envs stepped one at a time in this process (one worker)."""

    def __init__(self, envs: DummyVecEnv) -> None:
        self.envs = envs
        self.queue: list[Result] = []

    def send_one(self, index: int, action: Any) -> None:
        """Step env ``index`` now; the result waits for :meth:`receive_ready`."""
        self.queue.append((index, *step_single(self.envs, index, action)))

    def receive_ready(self) -> list[Result]:
        """Every result stepped since the last call."""
        ready, self.queue = self.queue, []
        return ready


def single_env_stepper(env: VecEnv) -> tuple[SingleEnvStepper, StopFlag | None]:
    """The per-env stepper under ``env`` and the stop flag of its :class:`StopBeforeStep`.

    Raises:
        ConfigError: ``env`` cannot step one env alone (another wrapper, or SB3's
            ``SubprocVecEnv``: build the envs with ``make_vec_env(..., rollout="async")``).
    """
    flag: StopFlag | None = None
    inner: Any = env
    while isinstance(inner, VecEnvWrapper):
        if not isinstance(inner, StopBeforeStep):
            raise ConfigError(
                f"train.rollout 'async' cannot step through {type(inner).__name__} "
                "(it changes the envs' steps as a whole); use train.rollout 'lockstep'")
        flag = inner.flag
        inner = inner.venv
    if isinstance(inner, WorkerPoolVecEnv):
        return inner, flag
    if isinstance(inner, DummyVecEnv):
        return LocalStepper(inner), flag
    raise ConfigError(
        f"train.rollout 'async' needs envs from make_vec_env(..., rollout='async') "
        f"(a worker pool or one process), got {type(inner).__name__}")


class AsyncRolloutPPO(PPO):
    """SB3 PPO whose rollouts step each env on its own (see the module notes), updated by
    :func:`~pulslam.training.ppo_update.ppo_update` (SB3's update, less overhead)."""

    def train(self) -> None:
        """PPO's update on the collected rollout (SB3's algorithm and loss)."""
        ppo_update(self)

    def _policy_outputs(self, latest: Any) -> tuple[np.ndarray, np.ndarray, torch.Tensor]:
        """Action probabilities, values and normalised logits of the whole ``(n_envs, …)``
        batch of latest observations; each row depends on its own observation only."""
        policy = self.policy
        with torch.no_grad():
            features = policy.extract_features(obs_as_tensor(latest, self.device))
            if policy.share_features_extractor:
                latent_pi, latent_vf = policy.mlp_extractor(features)
            else:
                latent_pi = policy.mlp_extractor.forward_actor(features[0])
                latent_vf = policy.mlp_extractor.forward_critic(features[1])
            logits = policy.action_net(latent_pi)
            log_probs = logits - logits.logsumexp(dim=-1, keepdim=True)  # as torch's Categorical
            values = policy.value_net(latent_vf).flatten()
        return log_probs.exp().numpy(), values.numpy(), log_probs

    def _terminal_value(self, terminal_obs: Any, fast: NumpyActorCritic | None) -> float:
        if fast is not None:  # the same numbers as a worker's (actor_rollout)
            return fast(terminal_obs)[1]
        with torch.no_grad():
            obs = self.policy.obs_to_tensor(terminal_obs)[0]
            return float(self.policy.predict_values(obs)[0, 0])

    def collect_rollouts(self, env: VecEnv, callback: BaseCallback,
                         rollout_buffer: RolloutBuffer, n_rollout_steps: int) -> bool:
        """Fill ``rollout_buffer`` with ``n_rollout_steps`` transitions of every env, each env
        stepped on its own.

        With a worker pool and the paper's network, each worker chooses its envs' actions
        itself with the policy's NumPy copy (:func:`~pulslam.training.worker_pool.
        actor_rollout`) and streams the transitions back; otherwise the main process answers
        each returned step. Both give the same rollout. A stop request (Ctrl-C,
        :class:`StopBeforeStep`'s flag) brings every env to the same number of steps, then
        raises :class:`StopRequested` with the buffer's ``pos`` at it.
        """
        if not isinstance(self.action_space, spaces.Discrete):
            raise ConfigError("train.rollout 'async' needs a discrete action space, got "
                              f"{self.action_space}; use train.rollout 'lockstep'")
        assert self._last_obs is not None, "No previous observation was provided"
        stepper, flag = single_env_stepper(env)
        if flag is not None and flag.requested:
            raise StopRequested
        self.policy.set_training_mode(False)
        rollout_buffer.reset()
        callback.on_rollout_start()
        latest = _copy_obs(self._last_obs)
        starts = np.array(self._last_episode_starts, dtype=bool).copy()
        fast = numpy_actor_critic(self.policy) if isinstance(latest, dict) else None
        if isinstance(stepper, WorkerPoolVecEnv) and fast is not None:
            ok, target = self._collect_by_actors(stepper, fast, flag, callback, rollout_buffer,
                                                 n_rollout_steps, latest, starts)
        else:
            ok, target = self._collect_from_main(stepper, fast, flag, callback, rollout_buffer,
                                                 n_rollout_steps, latest, starts)
        if not ok:
            return False
        self._last_obs = latest
        self._last_episode_starts = starts
        rollout_buffer.pos = target
        if target < n_rollout_steps:  # stopped: train_partial_rollout finishes this rollout
            raise StopRequested
        rollout_buffer.full = True
        with torch.no_grad():
            last_values = self.policy.predict_values(obs_as_tensor(latest, self.device))
        rollout_buffer.compute_returns_and_advantage(last_values=last_values, dones=starts)
        callback.update_locals({"dones": starts, "infos": []})
        callback.on_rollout_end()
        return True

    def _after_steps(self, callback: BaseCallback, n_envs: int,
                     done_infos: list[tuple[int, bool, dict]]) -> bool:
        """Count the steps, run the callbacks (SB3's ``dones`` / ``infos`` locals, one entry
        per env), feed SB3's episode-info buffer; ``False`` if a callback stops training."""
        dones = np.zeros(n_envs, dtype=bool)
        infos: list[dict] = [{} for _ in range(n_envs)]
        for i, done, info in done_infos:
            dones[i], infos[i] = done, info
        self.num_timesteps += len(done_infos)
        callback.update_locals({"dones": dones, "infos": infos})
        if not callback.on_step():
            return False
        self._update_info_buffer([info for _, _, info in done_infos],
                                 np.array([done for _, done, _ in done_infos]))
        return True

    def _collect_by_actors(self, pool: WorkerPoolVecEnv, fast: NumpyActorCritic,
                           flag: StopFlag | None, callback: BaseCallback,
                           buffer: RolloutBuffer, n_steps: int, latest: dict[str, np.ndarray],
                           starts: np.ndarray) -> tuple[bool, int]:
        """Each worker runs its envs' rollout; the transitions are stored as they arrive."""
        n_envs = len(starts)
        pool.start_rollouts([
            {"policy": fast, "gamma": self.gamma, "n_steps": n_steps, "seed": self.seed,
             "first_timestep": self.num_timesteps,
             "obs": [{k: v[i] for k, v in latest.items()} for i in block],
             "starts": [bool(starts[i]) for i in block]} for block in pool.blocks])
        steps = np.zeros(n_envs, dtype=np.int64)
        ended: dict[int, int] = {}  # worker -> rounds at which it stopped or finished
        finished: set[int] = set()
        stopping, continued, ok = False, False, True
        while len(finished) < len(pool.blocks):
            for worker, (kind, data) in pool.receive_messages():
                if kind == "round":
                    for i, obs, action, reward, start, value, log_prob, _, _ in data:
                        _store(buffer, int(steps[i]), i, obs, action, reward, start, value,
                               log_prob)
                        steps[i] += 1
                    ok = self._after_steps(callback, n_envs,
                                           [(r[0], r[7], r[8]) for r in data]) and ok
                elif kind == "stopped":
                    ended[worker] = int(data)
                else:  # "done": the envs' latest observations and episode starts
                    finished.add(worker)
                    ended.setdefault(worker, int(steps[pool.blocks[worker].start]))
                    for i, obs, start in zip(pool.blocks[worker], *data, strict=True):
                        _set_row(latest, i, obs)
                        starts[i] = start
            if not stopping and (not ok or (flag is not None and flag.requested)):
                stopping = True
                for worker in range(len(pool.blocks)):
                    if worker not in finished:
                        pool.send_to(worker, ("stop", None))
            if stopping and not continued and len(ended) == len(pool.blocks):
                continued = True
                target = max(ended.values())
                for worker in range(len(pool.blocks)):
                    if worker not in finished:
                        pool.send_to(worker, ("continue_to", target))
        return ok, int(steps.min())

    def _collect_from_main(self, stepper: SingleEnvStepper, fast: NumpyActorCritic | None,
                           flag: StopFlag | None, callback: BaseCallback,
                           buffer: RolloutBuffer, n_steps: int, latest: Any,
                           starts: np.ndarray) -> tuple[bool, int]:
        """The main process chooses each env's next action as soon as its step is back."""
        n_envs = len(starts)
        streams = [env_stream(self.seed, self.num_timesteps, i) for i in range(n_envs)]
        steps = np.zeros(n_envs, dtype=np.int64)
        target = n_steps
        pending: dict[int, tuple[int, float, float]] = {}  # env -> (action, value, log-prob)

        def decide(indices: list[int]) -> None:
            if not indices:
                return
            if fast is None:
                probabilities, values, log_probs = self._policy_outputs(latest)
            for i in indices:
                if fast is not None:
                    pending[i] = act(fast, _row(latest, i), streams[i])
                    action = pending[i][0]
                else:
                    action = sample_category(probabilities[i], float(streams[i].random()))
                    pending[i] = (action, float(values[i]), float(log_probs[i, action]))
                stepper.send_one(i, action)

        decide(list(range(n_envs)))
        while pending:
            ready = stepper.receive_ready()
            for i, obs, reward, done, info in ready:
                action, value, log_prob = pending.pop(i)
                reward = bootstrapped_reward(reward, done, info,
                                             lambda o: self._terminal_value(o, fast), self.gamma)
                _store(buffer, int(steps[i]), i, _row(latest, i), action, reward, starts[i],
                       value, log_prob)
                steps[i] += 1
                starts[i] = done
                _set_row(latest, i, obs)
            if not self._after_steps(callback, n_envs, [(r[0], r[3], r[4]) for r in ready]):
                _drain(stepper, pending)
                return False, int(steps.min())
            if flag is not None and flag.requested and target == n_steps:
                target = int(max(steps.max(), max((steps[i] + 1 for i in pending), default=0)))
            decide([i for i, *_ in ready if steps[i] < target])
        return True, target


def _copy_obs(obs: Any) -> Any:
    if isinstance(obs, dict):
        return {key: np.array(value, copy=True) for key, value in obs.items()}
    return np.array(obs, copy=True)


def _set_row(latest: Any, i: int, obs: Any) -> None:
    if isinstance(latest, dict):
        for key in latest:
            latest[key][i] = obs[key]
    else:
        latest[i] = obs


def _row(latest: Any, i: int) -> Any:
    return {key: value[i] for key, value in latest.items()} if isinstance(latest, dict) else (
        latest[i])


def _store(buffer: RolloutBuffer, t: int, i: int, obs: Any, action: int, reward: float,
           episode_start: bool, value: float, log_prob: float) -> None:
    """Env ``i``'s transition at step ``t`` of the rollout, as ``RolloutBuffer.add`` stores it;
    ``obs`` is the observation the action was chosen on."""
    if isinstance(buffer, DictRolloutBuffer):
        for key in buffer.observations:
            buffer.observations[key][t, i] = obs[key]
    else:
        buffer.observations[t, i] = obs
    buffer.actions[t, i] = action
    buffer.rewards[t, i] = reward
    buffer.episode_starts[t, i] = float(episode_start)
    buffer.values[t, i] = value
    buffer.log_probs[t, i] = log_prob


def _drain(stepper: SingleEnvStepper, pending: dict[int, Any]) -> None:
    """Receive the steps still in flight (their transitions are dropped)."""
    while pending:
        for i, *_ in stepper.receive_ready():
            pending.pop(i, None)

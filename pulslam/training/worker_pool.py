"""Training envs stepped by a few worker processes, each holding several envs in turn.

SB3's ``SubprocVecEnv`` runs one env per process and steps them in lock-step: every vector
step waits for the slowest env. Our envs cost little on most steps and a lot on a few (a
SLAM keyframe with its match, a guide replan, a world drawn at reset), so with one env per
process the wait is for whichever env had the expensive step, and the policy's forward pass
in the main process runs while every worker sits idle. :class:`WorkerPoolVecEnv` gives each
of ``n_workers`` processes a contiguous block of envs that it steps one after the other (an
SB3 ``DummyVecEnv`` inside the worker): a worker's time per vector step is then the *sum*
over its block, whose expensive steps average out, and the main process answers for many
envs with one forward pass and one message per worker.

Stepping the first block in the main process instead (between sending and collecting) was
measured slower on a 2-core machine (`benchmarks/bench_train.py`, 8 envs: 566–596 against
592–659 steps/s), and so was a third worker (505–557).

Env ``i`` is built by ``env_fns[i]`` and seeded exactly as by ``SubprocVecEnv`` or
``DummyVecEnv`` with the same functions, so the rollouts are the same whatever the number of
workers (``tests/test_worker_pool.py``).
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import selectors
import signal
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv
from stable_baselines3.common.vec_env.base_vec_env import (
    CloudpickleWrapper,
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

from pulslam.training.envs import check_n_workers
from pulslam.training.numpy_policy import act, env_stream


def worker_blocks(n_envs: int, n_workers: int) -> list[range]:
    """Contiguous env-index blocks, one per worker, sizes differing by at most one."""
    check_n_workers(n_workers, n_envs)
    base, extra = divmod(n_envs, n_workers)
    blocks, start = [], 0
    for w in range(n_workers):
        size = base + (1 if w < extra else 0)
        blocks.append(range(start, start + size))
        start += size
    return blocks


def step_single(envs: DummyVecEnv, index: int, action: Any) -> tuple[Any, float, bool, dict]:
    """Step env ``index`` of ``envs`` alone, with ``DummyVecEnv``'s semantics for that env.

    ``(obs, reward, done, info)``: ``done`` is terminated or truncated, ``info`` carries
    ``TimeLimit.truncated`` and, when done, ``terminal_observation``; a finished episode is
    reset at once (without a seed, as ``DummyVecEnv`` does) and ``obs`` is the reset's.
    Used by the per-env (``async``) rollout collection, which steps each env on its own.
    """
    env = envs.envs[index]
    obs, reward, terminated, truncated, info = env.step(action)
    done = bool(terminated or truncated)
    info["TimeLimit.truncated"] = bool(truncated and not terminated)
    if done:
        info["terminal_observation"] = obs
        obs, envs.reset_infos[index] = env.reset()
    return obs, float(reward), done, info


def bootstrapped_reward(reward: float, done: bool, info: dict,
                        value_of: Callable[[Any], float], gamma: float) -> float:
    """``reward``, plus ``gamma × V(terminal observation)`` when a time limit cut the
    episode (SB3's handling of truncation in ``collect_rollouts``)."""
    if done and info.get("TimeLimit.truncated", False) and (
            info.get("terminal_observation") is not None):
        return reward + gamma * value_of(info["terminal_observation"])
    return reward


def actor_rollout(envs: DummyVecEnv, remote: Any, first_index: int, job: dict[str, Any]) -> None:
    """Collect a rollout of ``envs`` in this worker with the policy's NumPy copy.

    ``job``: ``policy`` (a :class:`~pulslam.training.numpy_policy.NumpyActorCritic`),
    ``gamma``, ``n_steps``, ``seed``, ``first_timestep`` and each env's current ``obs`` and
    ``starts`` (episode-start flag). Each round steps every env of the block once, drawing its
    action from its own stream (:func:`~pulslam.training.numpy_policy.env_stream`, env index
    ``first_index + i``), and sends ``("round", records)``; a truncated step's reward is
    bootstrapped with ``gamma × V(terminal observation)``. A ``("stop", None)`` from the main
    process is answered with ``("stopped", rounds done)``, then the worker steps on to the
    ``("continue_to", T)`` it is sent. Ends with ``("done", (obs, starts))``.
    """
    policy, gamma = job["policy"], float(job["gamma"])
    obs, starts = list(job["obs"]), list(job["starts"])
    streams = [env_stream(job["seed"], job["first_timestep"], first_index + i)
               for i in range(len(obs))]
    target, rounds, stopping = int(job["n_steps"]), 0, False
    while rounds < target:
        records = []
        for i, stream in enumerate(streams):
            action, value, log_prob = act(policy, obs[i], stream)
            new_obs, reward, done, info = step_single(envs, i, action)
            reward = bootstrapped_reward(reward, done, info, lambda o: policy(o)[1], gamma)
            records.append((first_index + i, obs[i], action, reward, starts[i], value,
                            log_prob, done, info))
            obs[i], starts[i] = new_obs, done
        rounds += 1
        remote.send(("round", records))
        if not stopping and remote.poll():
            command, _ = remote.recv()
            if command == "stop":
                remote.send(("stopped", rounds))
                target = int(remote.recv()[1])  # ("continue_to", T)
                stopping = True
    remote.send(("done", (obs, starts)))


def _serve(remote: Any, parent_remote: Any, fns: CloudpickleWrapper) -> None:
    """A worker's loop: a ``DummyVecEnv`` of its block, driven by (command, data) messages."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the main process's to handle
    parent_remote.close()
    envs = DummyVecEnv(fns.var)
    try:
        while True:
            command, data = remote.recv()
            if command == "rollout":  # a whole rollout, actions chosen here
                actor_rollout(envs, remote, data["first_index"], data)
            elif command == "stop":  # came after this worker's rollout had ended
                continue
            elif command == "step_one":  # one env on its own: (local index, action)
                local, action = data
                remote.send((local, *step_single(envs, local, action)))
            elif command == "step":
                obs, rewards, dones, infos = envs.step(data)
                remote.send((obs, rewards, dones, infos, list(envs.reset_infos)))
            elif command == "reset":
                seeds, options = data
                envs._seeds = list(seeds)
                envs._options = list(options)
                obs = envs.reset()
                remote.send((obs, list(envs.reset_infos)))
            elif command == "get_spaces":
                remote.send((envs.observation_space, envs.action_space))
            elif command == "get_attr":
                remote.send(envs.get_attr(data[0], data[1]))
            elif command == "has_attr":
                remote.send(envs.has_attr(data))
            elif command == "set_attr":
                envs.set_attr(data[0], data[1], data[2])
                remote.send(None)
            elif command == "env_method":
                name, args, kwargs, indices = data
                remote.send(envs.env_method(name, *args, indices=indices, **kwargs))
            elif command == "is_wrapped":
                remote.send(envs.env_is_wrapped(data[0], data[1]))
            elif command == "close":
                break
            else:
                raise NotImplementedError(f"worker pool: unknown command {command!r}")
    except EOFError:  # the main process went away
        pass
    finally:
        envs.close()
        remote.close()


class WorkerPoolVecEnv(VecEnv):
    """``len(env_fns)`` envs in ``n_workers`` blocks (see the module notes).

    Args:
        env_fns: one function per env; picklable with cloudpickle.
        n_workers: blocks of contiguous envs (``worker_blocks``), each stepped by one process.
        start_method: multiprocessing start method (default ``forkserver`` where available,
            like SB3's ``SubprocVecEnv``).
    """

    def __init__(self, env_fns: Sequence[Callable[[], gym.Env]], n_workers: int,
                 start_method: str | None = None) -> None:
        self.blocks = worker_blocks(len(env_fns), n_workers)
        if start_method is None:
            start_method = ("forkserver" if "forkserver" in mp.get_all_start_methods()
                            else "spawn")
        ctx = mp.get_context(start_method)
        self.remotes: list[Any] = []
        self.processes: list[Any] = []
        for block in self.blocks:
            remote, work_remote = ctx.Pipe()
            fns = CloudpickleWrapper([env_fns[i] for i in block])
            process = ctx.Process(target=_serve, args=(work_remote, remote, fns), daemon=True)
            process.start()
            work_remote.close()
            self.remotes.append(remote)
            self.processes.append(process)
        self.waiting = False
        self.in_flight = 0  # single-env steps sent and not yet received
        self._selector = selectors.DefaultSelector()  # built once: receive_ready runs per step
        for worker, remote in enumerate(self.remotes):
            self._selector.register(remote, selectors.EVENT_READ, worker)
        self.closed = False
        self.remotes[0].send(("get_spaces", None))
        observation_space, action_space = self.remotes[0].recv()
        super().__init__(len(env_fns), observation_space, action_space)

    # --- stepping ---------------------------------------------------------------------------

    def step_async(self, actions: np.ndarray) -> None:
        """Send each worker the actions of its block."""
        actions = np.asarray(actions)
        for remote, block in zip(self.remotes, self.blocks, strict=True):
            remote.send(("step", actions[block.start:block.stop]))
        self.waiting = True

    def step_wait(self) -> VecEnvStepReturn:
        """Gather every worker's block, in env order."""
        results = [remote.recv() for remote in self.remotes]
        self.waiting = False
        self.reset_infos = [info for r in results for info in r[4]]
        infos = [info for r in results for info in r[3]]
        return (self._concat_obs([r[0] for r in results]),
                np.concatenate([r[1] for r in results]),
                np.concatenate([r[2] for r in results]), infos)

    def send_one(self, index: int, action: Any) -> None:
        """Start a step of env ``index`` alone; its result comes from :meth:`receive_ready`."""
        worker = self._worker_of(index)
        self.remotes[worker].send(("step_one", (index - self.blocks[worker].start, action)))
        self.in_flight += 1

    def receive_ready(self) -> list[tuple[int, Any, float, bool, dict]]:
        """Every single-env result that has arrived (waiting for at least one):
        ``(env index, obs, reward, done, info)`` in the order the workers sent them."""
        if self.in_flight == 0:
            raise RuntimeError("receive_ready: no single-env step is in flight")
        results = []
        for key, _ in self._selector.select():  # one message from each worker that has one
            local, obs, reward, done, info = self.remotes[key.data].recv()
            results.append((self.blocks[key.data].start + local, obs, reward, done, info))
        self.in_flight -= len(results)
        return results

    def start_rollouts(self, jobs: list[dict[str, Any]]) -> None:
        """Send each worker its rollout job (see :func:`actor_rollout`)."""
        for worker, (remote, job) in enumerate(zip(self.remotes, jobs, strict=True)):
            remote.send(("rollout", dict(job, first_index=self.blocks[worker].start)))

    def send_to(self, worker: int, message: tuple[str, Any]) -> None:
        """Send ``message`` to one worker during a rollout (``stop``, ``continue_to``)."""
        self.remotes[worker].send(message)

    def receive_messages(self) -> list[tuple[int, Any]]:
        """``(worker, message)`` for one message of every worker that has one (waiting for
        at least one)."""
        return [(key.data, self.remotes[key.data].recv()) for key, _ in self._selector.select()]

    def _worker_of(self, index: int) -> int:
        for worker, block in enumerate(self.blocks):
            if index in block:
                return worker
        raise IndexError(f"env index {index} is not in 0..{self.num_envs - 1}")

    def reset(self) -> VecEnvObs:
        """Reset every env with the seeds and options set by ``seed`` / ``set_options``."""
        for remote, block in zip(self.remotes, self.blocks, strict=True):
            remote.send(("reset", ([self._seeds[i] for i in block],
                                   [self._options[i] for i in block])))
        results = [remote.recv() for remote in self.remotes]
        self.reset_infos = [info for r in results for info in r[1]]
        self._reset_seeds()
        self._reset_options()
        return self._concat_obs([r[0] for r in results])

    def _concat_obs(self, parts: list[Any]) -> VecEnvObs:
        if isinstance(parts[0], dict):
            return {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}
        if isinstance(parts[0], tuple):
            return tuple(np.concatenate([p[k] for p in parts]) for k in range(len(parts[0])))
        return np.concatenate(parts)

    def close(self) -> None:
        """Stop the workers (waiting for a step in flight first) and close the pipes.

        A worker that died (an env raised; its traceback is on stderr) is not waited for, so
        the error that stopped training is the one the caller sees, not a second one here.
        """
        if self.closed:
            return
        self.closed = True
        with contextlib.suppress(EOFError, OSError):
            if self.waiting:
                for remote in self.remotes:
                    remote.recv()
            while self.in_flight > 0:
                self.receive_ready()
        for remote in self.remotes:
            with contextlib.suppress(OSError):
                remote.send(("close", None))
        for process in self.processes:
            process.join(timeout=10)
            if process.is_alive():
                process.terminate()
                process.join()
        self._selector.close()
        for remote in self.remotes:
            remote.close()

    # --- attributes and methods of single envs ----------------------------------------------

    def _targets(self, indices: VecEnvIndices) -> list[tuple[int, list[int]]]:
        """``(worker, local indices)`` for the requested env indices, in env order."""
        wanted = list(self._get_indices(indices))
        targets: list[tuple[int, list[int]]] = []
        for b, block in enumerate(self.blocks):
            local = [i - block.start for i in wanted if i in block]
            if local:
                targets.append((b, local))
        return targets

    def _ask(self, command: str, data: Callable[[list[int]], Any],
             indices: VecEnvIndices) -> list[Any]:
        """Send ``command`` (``data(local indices)``) to the workers holding ``indices``;
        their answers in env order."""
        targets = self._targets(indices)
        for w, local in targets:
            self.remotes[w].send((command, data(local)))
        answers: list[Any] = []
        for w, _ in targets:
            answer = self.remotes[w].recv()
            answers += answer if isinstance(answer, list) else [answer]
        return answers

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """An attribute of each selected env."""
        return self._ask("get_attr", lambda local: (attr_name, local), indices)

    def has_attr(self, attr_name: str) -> bool:
        """Whether every env has the attribute."""
        return all(self._ask("has_attr", lambda local: attr_name, None))

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set an attribute of each selected env."""
        self._ask("set_attr", lambda local: (attr_name, value, local), indices)

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        """Call a method of each selected env; its results in env order."""
        return self._ask("env_method",
                         lambda local: (method_name, method_args, method_kwargs, local), indices)

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper],
                       indices: VecEnvIndices = None) -> list[bool]:
        """Whether each selected env is wrapped with ``wrapper_class``."""
        return self._ask("is_wrapped", lambda local: (wrapper_class, local), indices)

    def get_images(self) -> Sequence[np.ndarray | None]:
        """Rendering is not supported by training workers."""
        return [None] * self.num_envs

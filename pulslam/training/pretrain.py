"""Behaviour-cloning warm start: the policy first imitates the frontier explorer, then PPO.

PPO from a random policy spends most of a small budget learning not to drive into walls;
on a distribution of unseen worlds that is hundreds of thousands of steps before any
exploring behaviour appears. With ``train.pretrain_steps > 0`` (off by default: the paper
trains from scratch) :func:`pretrain_policy` first

1. drives the training env with a **teacher** — the frontier explorer, whose ``(v, ω)``
   commands are mapped to the nearest discrete action (:func:`nearest_action`) — for
   ``pretrain_steps`` env steps, recording the agent's observation and the teacher's action
   (the last ``DROP_BEFORE_COLLISION`` steps before a collision are dropped: they show what
   not to do);
2. fits the policy head to those actions by cross-entropy and the value head to the
   discounted return-to-go of the teacher's episodes under the configured reward (so PPO's
   first advantages are not measured against an untrained critic), ``train.pretrain_epochs``
   passes, minibatches of ``train.batch_size``, Adam at ``train.learning_rate``.

PPO then trains that policy with the configured reward (PUR) as usual; the warm start only
sets the initial weights. The teacher sees the same SLAM estimate as the agent, never the
ground truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from pulslam.config import PulslamConfig

DROP_BEFORE_COLLISION = 15
"""Steps before a collision that are not imitated."""
VALUE_SCALE = 100.0
"""Returns are divided by this in the value loss (PUR returns reach a few hundred)."""
EPISODE_STEPS = 1500
"""Teacher episodes are cut after this many steps, so the demonstrations span more worlds."""


def nearest_action(command: tuple[float, float] | None,
                   actions: tuple[tuple[float, float], ...]) -> int:
    """The discrete action closest to a continuous ``(v, ω)`` command.

    Distance in time-normalised units: ``v`` over the fastest action's speed and ``ω`` over
    the fastest turn. ``None`` (the teacher has finished) maps to the first in-place turn if
    there is one, else to the first turning action.
    """
    v_scale = max(abs(a[0]) for a in actions) or 1.0
    w_scale = max(abs(a[1]) for a in actions) or 1.0
    if command is None:
        spins = [i for i, a in enumerate(actions) if a[0] == 0.0 and a[1] > 0]
        return spins[0] if spins else 1
    v, w = command
    spins = [i for i, a in enumerate(actions) if a[0] == 0.0]
    if abs(v) < 0.25 * v_scale and spins:  # a stop or an in-place turn: turn in place
        return max(spins, key=lambda i: actions[i][1] * (1.0 if w >= 0 else -1.0))
    best, best_d = 0, math.inf
    for i, (av, aw) in enumerate(actions):
        d = ((v - av) / v_scale) ** 2 + ((w - aw) / w_scale) ** 2
        if d < best_d - 1e-12:
            best, best_d = i, d
    return best


@dataclass
class Demonstrations:
    """Observations (a dict of ``(K, …)`` arrays), the teacher's actions ``(K,)`` and, when
    recorded, the discounted return-to-go ``(K,)`` of each step."""

    observations: dict[str, np.ndarray]
    actions: np.ndarray
    episodes: int
    collisions: int
    returns: np.ndarray | None = None


def discounted_returns(rewards: list[float], gamma: float) -> np.ndarray:
    """``G_t = r_t + γ·G_{t+1}`` over one episode (the last step's ``G = r``)."""
    out = np.zeros(len(rewards))
    g = 0.0
    for i in range(len(rewards) - 1, -1, -1):
        g = rewards[i] + gamma * g
        out[i] = g
    return out


def collect_demonstrations(env: Any, steps: int, seed: int, config: PulslamConfig
                           ) -> Demonstrations:
    """Drive ``env`` (an unwrapped :class:`pulslam.env.ExplorationEnv`) with the teacher."""
    from pulslam.explore.frontier import FrontierExplorer

    teacher = FrontierExplorer.from_config(config.explore)
    commands = env.agent.commands
    keys = list(env.observation_space.spaces)
    store: dict[str, list[np.ndarray]] = {k: [] for k in keys}
    actions: list[int] = []
    returns: list[np.ndarray] = []
    episodes = collisions = 0
    obs, _ = env.reset(seed=seed)
    teacher.reset(env.run)
    episode_obs: list[dict[str, np.ndarray]] = []
    episode_act: list[int] = []
    episode_rew: list[float] = []
    while len(actions) < steps:
        action = nearest_action(teacher.command(env.run), commands)
        episode_obs.append(obs)
        episode_act.append(action)
        obs, reward, terminated, truncated, info = env.step(action)
        episode_rew.append(float(reward))
        if terminated or truncated or env.run.steps >= min(EPISODE_STEPS,
                                                           config.env.max_episode_steps):
            keep = len(episode_act)
            if info.get("termination_reason") == "collision":
                collisions += 1
                keep = max(0, keep - DROP_BEFORE_COLLISION)
            for o in episode_obs[:keep]:
                for k in keys:
                    store[k].append(o[k])
            actions += episode_act[:keep]
            returns.append(discounted_returns(episode_rew, config.train.gamma)[:keep])
            episodes += 1
            episode_obs, episode_act, episode_rew = [], [], []
            obs, _ = env.reset()
            teacher.reset(env.run)
    return Demonstrations({k: np.asarray(v[:steps], dtype=np.float32) for k, v in store.items()},
                          np.asarray(actions[:steps], dtype=np.int64), episodes, collisions,
                          np.concatenate(returns)[:steps].astype(np.float32))


def behaviour_clone(policy: Any, demos: Demonstrations, epochs: int, batch_size: int,
                    learning_rate: float, seed: int) -> list[float]:
    """Fit ``policy`` (an SB3 actor-critic policy) to the demonstrations; mean loss per epoch."""
    import torch

    gen = torch.Generator().manual_seed(int(seed))
    obs = {k: torch.as_tensor(v) for k, v in demos.observations.items()}
    target = torch.as_tensor(demos.actions)
    values = None if demos.returns is None else torch.as_tensor(demos.returns)
    optimiser = torch.optim.Adam(policy.parameters(), lr=learning_rate)
    n = int(target.shape[0])
    losses: list[float] = []
    policy.set_training_mode(True)
    for _ in range(int(epochs)):
        order = torch.randperm(n, generator=gen)
        total = 0.0
        for start in range(0, n, batch_size):
            idx = order[start : start + batch_size]
            batch = {k: v[idx] for k, v in obs.items()}
            if values is None:
                loss = -policy.get_distribution(batch).log_prob(target[idx]).mean()
            else:
                value, log_prob, _ = policy.evaluate_actions(batch, target[idx])
                # return-to-go scaled to O(1) in the loss; the head still predicts returns
                loss = -log_prob.mean() + 0.5 * torch.mean(
                    ((value.flatten() - values[idx]) / VALUE_SCALE) ** 2)
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            total += float(loss) * len(idx)
        losses.append(total / n)
    policy.set_training_mode(False)
    return losses


def pretrain_policy(model: Any, env: Any, config: PulslamConfig, seed: int) -> dict[str, Any]:
    """Collect demonstrations with ``env`` and clone them into ``model.policy``; a summary."""
    t = config.train
    demos = collect_demonstrations(env, t.pretrain_steps, seed, config)
    losses = behaviour_clone(model.policy, demos, t.pretrain_epochs, t.batch_size,
                             t.learning_rate, seed)
    counts = np.bincount(demos.actions, minlength=len(env.agent.commands))
    return {"steps": int(demos.actions.size), "episodes": demos.episodes,
            "collisions": demos.collisions, "action_counts": counts.tolist(),
            "loss_first": losses[0] if losses else None,
            "loss_last": losses[-1] if losses else None}

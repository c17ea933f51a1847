"""Behaviour-cloning warm start: the policy first imitates a teacher, then PPO.

PPO from a random policy spends most of a small budget learning not to drive into walls;
on a distribution of unseen worlds that is hundreds of thousands of steps before any
exploring behaviour appears. With ``train.pretrain_steps > 0`` (off by default: the paper
trains from scratch) :func:`pretrain_policy` first

1. drives the training env with the teacher of ``train.pretrain_teacher``
   (:mod:`pulslam.training.teachers`) for ``pretrain_steps`` env steps, recording the agent's
   observation and the teacher's action (the last ``DROP_BEFORE_COLLISION`` steps before a
   collision are dropped: they show what not to do);
2. fits the policy head to those actions by cross-entropy and the value head to the
   discounted return-to-go of the episodes under the configured reward (so PPO's first
   advantages are not measured against an untrained critic), ``train.pretrain_epochs``
   passes, minibatches of ``train.batch_size``, Adam at ``train.learning_rate``;
3. runs ``train.dagger_rounds`` rounds of DAgger (Ross, Gordon & Bagnell 2011): the policy
   drives greedily for ``train.dagger_steps`` env steps, the teacher labels every state it
   visits, and the policy is fitted again on all data so far — the states a cloned policy
   reaches by its own mistakes are then in its training data.

PPO then trains that policy with the configured reward (PUR) as usual; the warm start only
sets the initial weights. The teacher sees the same SLAM estimate as the agent, never the
ground truth.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from pulslam.config import PulslamConfig
from pulslam.training.teachers import make_teacher, nearest_action

__all__ = ["Demonstrations", "behaviour_clone", "collect_demonstrations", "discounted_returns",
           "nearest_action", "pretrain_policy"]

DROP_BEFORE_COLLISION = 15
"""Steps before a collision that are not imitated."""
VALUE_SCALE = 100.0
"""Returns are divided by this in the value loss (PUR returns reach a few hundred)."""
EPISODE_STEPS = 1500
"""Teacher episodes are cut after this many steps, so the demonstrations span more worlds."""


@dataclass
class Demonstrations:
    """Observations (a dict of ``(K, …)`` arrays), the teacher's actions ``(K,)`` and, when
    recorded, the discounted return-to-go ``(K,)`` of each step."""

    observations: dict[str, np.ndarray]
    actions: np.ndarray
    episodes: int
    collisions: int
    returns: np.ndarray | None = None
    agreement: float | None = None
    """DAgger rounds: the fraction of steps on which the driver chose the teacher's action."""


def discounted_returns(rewards: list[float], gamma: float) -> np.ndarray:
    """``G_t = r_t + γ·G_{t+1}`` over one episode (the last step's ``G = r``)."""
    out = np.zeros(len(rewards))
    g = 0.0
    for i in range(len(rewards) - 1, -1, -1):
        g = rewards[i] + gamma * g
        out[i] = g
    return out


def collect_demonstrations(env: Any, steps: int, seed: int, config: PulslamConfig,
                           teacher: Any = None, driver: Any = None) -> Demonstrations:
    """Record ``steps`` env steps of the teacher's actions on ``env`` (an unwrapped
    :class:`pulslam.env.ExplorationEnv`).

    ``driver`` (an SB3 policy) drives instead of the teacher when given (a DAgger round):
    the recorded label is still the teacher's action in each state the driver visits, and
    every step is kept (the teacher's labels before a collision are the corrections).
    ``teacher`` defaults to ``train.pretrain_teacher``.
    """
    if teacher is None:
        teacher = make_teacher(config.train.pretrain_teacher, config, env.agent.commands)
    keys = list(env.observation_space.spaces)
    store: dict[str, list[np.ndarray]] = {k: [] for k in keys}
    actions: list[int] = []
    returns: list[np.ndarray] = []
    episodes = collisions = agree = 0
    obs, _ = env.reset(seed=seed)
    teacher.reset(env)
    episode_obs: list[dict[str, np.ndarray]] = []
    episode_act: list[int] = []
    episode_rew: list[float] = []
    while len(actions) < steps:
        label = teacher.act(env, obs)
        action = label
        if driver is not None:
            action = int(driver.predict(obs, deterministic=True)[0])
            agree += action == label
        episode_obs.append(obs)
        episode_act.append(label)
        obs, reward, terminated, truncated, info = env.step(action)
        episode_rew.append(float(reward))
        if terminated or truncated or env.run.steps >= min(EPISODE_STEPS,
                                                           config.env.max_episode_steps):
            keep = len(episode_act)
            if info.get("termination_reason") == "collision":
                collisions += 1
                if driver is None:
                    keep = max(0, keep - DROP_BEFORE_COLLISION)
            for o in episode_obs[:keep]:
                for k in keys:
                    store[k].append(o[k])
            actions += episode_act[:keep]
            returns.append(discounted_returns(episode_rew, config.train.gamma)[:keep])
            episodes += 1
            episode_obs, episode_act, episode_rew = [], [], []
            obs, _ = env.reset()
            teacher.reset(env)
    driven = len(actions)
    return Demonstrations({k: np.asarray(v[:steps], dtype=np.float32) for k, v in store.items()},
                          np.asarray(actions[:steps], dtype=np.int64), episodes, collisions,
                          np.concatenate(returns)[:steps].astype(np.float32),
                          agreement=None if driver is None else agree / max(driven, 1))


def merge_demonstrations(a: Demonstrations, b: Demonstrations) -> Demonstrations:
    """``a`` and ``b`` as one data set (DAgger's aggregation)."""
    returns = None
    if a.returns is not None and b.returns is not None:
        returns = np.concatenate((a.returns, b.returns))
    return Demonstrations(
        {k: np.concatenate((v, b.observations[k])) for k, v in a.observations.items()},
        np.concatenate((a.actions, b.actions)), a.episodes + b.episodes,
        a.collisions + b.collisions, returns)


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
            total += loss.item() * len(idx)
        losses.append(total / n)
    policy.set_training_mode(False)
    return losses


def pretrain_policy(model: Any, env: Any, config: PulslamConfig, seed: int,
                    log: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Collect demonstrations with ``env``, clone them into ``model.policy``, then run
    ``train.dagger_rounds`` DAgger rounds; a summary of each stage (``log`` gets one line
    per stage)."""
    t = config.train
    say = log or (lambda _: None)
    teacher = make_teacher(t.pretrain_teacher, config, env.agent.commands)
    demos = collect_demonstrations(env, t.pretrain_steps, seed, config, teacher)
    losses = behaviour_clone(model.policy, demos, t.pretrain_epochs, t.batch_size,
                             t.learning_rate, seed)
    counts = np.bincount(demos.actions, minlength=len(env.agent.commands))
    summary: dict[str, Any] = {
        "teacher": t.pretrain_teacher, "steps": int(demos.actions.size),
        "episodes": demos.episodes, "collisions": demos.collisions,
        "action_counts": counts.tolist(),
        "loss_first": losses[0] if losses else None,
        "loss_last": losses[-1] if losses else None, "dagger": []}
    say(f"warm start: {demos.actions.size:,} steps of the {t.pretrain_teacher} teacher "
        f"({demos.episodes} episodes, {demos.collisions} collisions) cloned, loss "
        f"{summary['loss_first']:.3f} → {summary['loss_last']:.3f}")
    for round_ in range(t.dagger_rounds):
        fresh = collect_demonstrations(env, t.dagger_steps, seed + 1 + round_, config,
                                       teacher, driver=model.policy)
        demos = merge_demonstrations(demos, fresh)
        losses = behaviour_clone(model.policy, demos, t.pretrain_epochs, t.batch_size,
                                 t.learning_rate, seed + 1 + round_)
        summary["dagger"].append({
            "round": round_ + 1, "steps": int(fresh.actions.size),
            "episodes": fresh.episodes, "collisions": fresh.collisions,
            "agreement": fresh.agreement, "data": int(demos.actions.size),
            "loss_last": losses[-1] if losses else None})
        say(f"DAgger round {round_ + 1}/{t.dagger_rounds}: the policy chose the teacher's "
            f"action on {100 * (fresh.agreement or 0.0):.1f} % of {fresh.actions.size:,} "
            f"steps ({fresh.collisions} collisions); refitted on {demos.actions.size:,}")
    return summary

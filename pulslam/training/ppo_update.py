"""PPO's update (SB3's ``PPO.train``) with less overhead per minibatch.

The same algorithm, loss and minibatch order as stable-baselines3 2.x: ``n_epochs`` passes, each
over a fresh ``np.random.permutation`` of the env-major flattened rollout cut into
``batch_size`` minibatches; advantages normalised per minibatch; the clipped surrogate, the
value loss (clipped if ``clip_range_vf``), the entropy term; the ``target_kl`` early stop;
gradient clipping to ``max_grad_norm``; the same ``train/*`` log entries. What differs is only
the bookkeeping: the rollout becomes tensors once per update instead of once per minibatch,
the loss statistics stay tensors until the end, the gradient norm uses the foreach kernels,
and the distribution's argument checks are off (its values are the network's own). For the
paper's network (:class:`~pulslam.policy_net.SharedBackbone`, discrete actions) the forward
pass is written out: the concatenated observation is built once, and the log-probabilities
and entropy come from one log-softmax. For a 4,096-step rollout of the paper's network this
takes about 0.85 s instead of SB3's 1.2 s on one core (``docs/experiments``); the numbers agree
with SB3's to float rounding (``tests/test_ppo_update.py``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.utils import explained_variance
from torch.distributions import Distribution
from torch.nn import functional as F

from pulslam.policy_net import SharedBackbone

Evaluate = Callable[[torch.Tensor], tuple[torch.Tensor, torch.Tensor, torch.Tensor]]


def _flat(array: np.ndarray, ready: bool) -> torch.Tensor:
    """A rollout array as SB3's ``swap_and_flatten`` orders it (env-major), as a tensor."""
    if ready:  # SB3's generator already flattened it in place
        return torch.as_tensor(array)
    shape = array.shape
    out = array.swapaxes(0, 1).reshape(shape[0] * shape[1], *shape[2:])
    return torch.as_tensor(np.ascontiguousarray(out))


def _evaluator(policy: Any, observations: Any, actions: torch.Tensor) -> Evaluate:
    """``batch indices → (values, log-probabilities, entropy)`` of the stored actions."""
    extractor = getattr(policy, "features_extractor", None)
    if (isinstance(extractor, SharedBackbone) and policy.share_features_extractor
            and isinstance(policy.action_space, spaces.Discrete)
            and isinstance(observations, dict)
            and all(isinstance(s, spaces.Box) for s in policy.observation_space.spaces.values())):
        inputs = torch.cat([torch.flatten(observations[k].float(), start_dim=1)
                            for k in extractor.keys], dim=1)

        def paper_network(index: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
            latent_pi, latent_vf = policy.mlp_extractor(extractor.backbone(inputs[index]))
            logits = policy.action_net(latent_pi)
            log_p = logits - logits.logsumexp(dim=-1, keepdim=True)  # as torch's Categorical
            log_prob = log_p.gather(1, actions[index].unsqueeze(1)).squeeze(1)
            entropy = -(log_p.clamp(min=torch.finfo(log_p.dtype).min) * log_p.exp()).sum(-1)
            return policy.value_net(latent_vf).flatten(), log_prob, entropy

        return paper_network

    def any_network(index: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        obs = ({k: v[index] for k, v in observations.items()} if isinstance(observations, dict)
               else observations[index])
        values, log_prob, entropy = policy.evaluate_actions(obs, actions[index])
        return values.flatten(), log_prob, entropy

    return any_network


def ppo_update(model: Any) -> None:
    """One PPO update of ``model`` (an SB3 ``PPO``) on its full rollout buffer."""
    policy = model.policy
    policy.set_training_mode(True)
    model._update_learning_rate(policy.optimizer)
    clip_range = model.clip_range(model._current_progress_remaining)
    clip_range_vf = (model.clip_range_vf(model._current_progress_remaining)
                     if model.clip_range_vf is not None else None)
    buffer = model.rollout_buffer
    ready = bool(buffer.generator_ready)
    n = buffer.buffer_size * buffer.n_envs
    observations: Any = ({k: _flat(v, ready) for k, v in buffer.observations.items()}
                         if isinstance(buffer.observations, dict)
                         else _flat(buffer.observations, ready))
    actions = _flat(buffer.actions, ready).reshape(n, -1)
    if isinstance(model.action_space, spaces.Discrete):
        actions = actions.long().flatten()
    old_values = _flat(buffer.values, ready).reshape(n)
    old_log_prob = _flat(buffer.log_probs, ready).reshape(n)
    advantages_all = _flat(buffer.advantages, ready).reshape(n)
    returns = _flat(buffer.returns, ready).reshape(n)
    evaluate = _evaluator(policy, observations, actions)
    parameters = list(policy.parameters())

    stats: list[torch.Tensor] = []  # per minibatch: policy, value, entropy loss, clip fraction
    approx_kl_divs: list[torch.Tensor] = []
    loss = torch.zeros(())
    continue_training = True
    validate = Distribution._validate_args
    Distribution.set_default_validate_args(False)
    try:
        for _epoch in range(model.n_epochs):
            approx_kl_divs = []
            order = torch.as_tensor(np.random.permutation(n))
            for start in range(0, n, model.batch_size):
                index = order[start:start + model.batch_size]
                values, log_prob, entropy = evaluate(index)
                advantages = advantages_all[index]
                if model.normalize_advantage and len(advantages) > 1:
                    advantages = (advantages - advantages.mean()) / (advantages.std() + 1e-8)
                ratio = torch.exp(log_prob - old_log_prob[index])
                policy_loss = -torch.min(
                    advantages * ratio,
                    advantages * torch.clamp(ratio, 1 - clip_range, 1 + clip_range)).mean()
                if clip_range_vf is not None:
                    old = old_values[index]
                    values = old + torch.clamp(values - old, -clip_range_vf, clip_range_vf)
                value_loss = F.mse_loss(returns[index], values)
                entropy_loss = -torch.mean(-log_prob if entropy is None else entropy)
                loss = policy_loss + model.ent_coef * entropy_loss + model.vf_coef * value_loss
                with torch.no_grad():
                    clipped = torch.mean((torch.abs(ratio - 1) > clip_range).float())
                    stats.append(torch.stack([policy_loss, value_loss, entropy_loss, clipped]))
                    log_ratio = log_prob - old_log_prob[index]
                    approx_kl_divs.append(torch.mean((torch.exp(log_ratio) - 1) - log_ratio))
                if model.target_kl is not None and (
                        approx_kl_divs[-1].item() > 1.5 * model.target_kl):
                    continue_training = False
                    break
                policy.optimizer.zero_grad()
                loss.backward()
                torch.nn.utils.clip_grad_norm_(parameters, model.max_grad_norm, foreach=True)
                policy.optimizer.step()
            model._n_updates += 1
            if not continue_training:
                break
    finally:
        Distribution.set_default_validate_args(bool(validate))

    means = torch.stack(stats).mean(dim=0).tolist() if stats else [float("nan")] * 4
    explained_var = explained_variance(buffer.values.flatten(), buffer.returns.flatten())
    record = model.logger.record
    record("train/entropy_loss", means[2])
    record("train/policy_gradient_loss", means[0])
    record("train/value_loss", means[1])
    record("train/approx_kl", float(torch.stack(approx_kl_divs).mean()) if approx_kl_divs
           else float("nan"))
    record("train/clip_fraction", means[3])
    record("train/loss", loss.item())
    record("train/explained_variance", explained_var)
    record("train/n_updates", model._n_updates, exclude="tensorboard")
    record("train/clip_range", clip_range)
    if clip_range_vf is not None:
        record("train/clip_range_vf", clip_range_vf)

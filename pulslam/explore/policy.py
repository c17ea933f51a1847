"""``policy``: the trained PUL-SLAM agent as an explorer (greedy or seeded-sampled actions).

Each step the explorer builds the observation exactly as :class:`pulslam.env.ExplorationEnv`
does — ``ŝ_t`` from the run's latest scan (:func:`pulslam.observation.sample_beams` with the
policy's ``n_beams`` / ``beam_sampling``) and the coverage ``c_t`` — takes the most probable of
the three actions (or, with ``sample=True``, samples one with a seeded generator, as the
agent acted during training) and returns its ``(v, ω)`` (``env.forward_speed`` /
``env.turn_rate`` of the policy's config). It ends the episode (``None``,
``termination_reason = "map_stagnation"``) when LSD's map update stagnation detector
(eq. 11–12) fires: the automatic termination of the RL methods. Collisions and the time cap
are the episode loop's business.

Models are read **weights only**: the network is rebuilt from the policy's ``config.yaml`` (the
paper's architecture, :mod:`pulslam.policy_net`) and the tensors of ``policy.pth`` inside the
SB3 zip are loaded with ``torch.load(weights_only=True)``; SB3's pickled ``data`` entry is never
unpickled. The default model is the shipped ``pul`` policy (``pulslam/policies/pul``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pulslam.agent import COLLISION, EXPLORED, SUCCESS, Agent, action_commands, observation_space
from pulslam.config import PulslamConfig, load_config
from pulslam.errors import CheckpointError, InvalidArgumentError
from pulslam.explore.base import register_explorer
from pulslam.stagnation import LIDAR_STATIC, MAP_STAGNATION

POLICIES_DIR = Path(__file__).resolve().parent.parent / "policies"
"""Shipped trained policies, one folder each (``pul/``, ``full/``, ``baseline/``, …)."""

DEFAULT_POLICY = "pul"
"""The policy ``--method policy`` loads when no model is given."""

MODEL_FILE = "model.zip"
CONFIG_FILE = "config.yaml"
STOP_REASONS: tuple[str, ...] = (MAP_STAGNATION, LIDAR_STATIC, EXPLORED, COLLISION, SUCCESS)
"""Termination reasons of the agent a policy explorer may stop on."""


@dataclass
class LoadedPolicy:
    """A policy network with the config it was trained with.

    Attributes:
        policy: SB3 ``MultiInputActorCriticPolicy`` in eval mode, on CPU.
        config: the training config (observation, actions, LSD parameters).
        source: the model file read.
    """

    policy: Any
    config: PulslamConfig
    source: Path

    def act(self, observation: dict[str, np.ndarray]) -> int:
        """The greedy action for one observation (as :meth:`Agent.reset`/``step`` give it)."""
        batch = {k: np.asarray(v, dtype=np.float32)[None, ...] for k, v in observation.items()}
        action, _ = self.policy.predict(batch, deterministic=True)
        return int(np.asarray(action).reshape(-1)[0])

    def probabilities(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        """``(A,) float64`` action probabilities of the policy head for one observation."""
        import torch

        batch = {k: torch.as_tensor(np.asarray(v, dtype=np.float32)[None, ...])
                 for k, v in observation.items()}
        with torch.no_grad():
            probs = self.policy.get_distribution(batch).distribution.probs
        return probs.numpy().astype(np.float64).reshape(-1)


def resolve_model(model: str | Path | None) -> Path:
    """Model file for ``model``: ``None`` (shipped ``full``), a shipped name, a folder or a zip.

    A folder may be a shipped policy or a run folder (``model.zip``, else the newest
    checkpoint). A path inside the shipped policies folder works from anywhere, e.g.
    ``"full/best_model.zip"``.
    """
    if model is None:
        model = DEFAULT_POLICY
    path = Path(model)
    if not path.exists() and (POLICIES_DIR / str(model)).exists():
        path = POLICIES_DIR / str(model)
    if path.is_dir():
        if (path / MODEL_FILE).is_file():
            return path / MODEL_FILE
        from pulslam.runfolder import latest_checkpoint

        return latest_checkpoint(path)[0]
    if path.is_file():
        return path
    shipped = sorted(p.name for p in POLICIES_DIR.glob("*") if (p / MODEL_FILE).is_file())
    raise CheckpointError(
        f"policy model {str(model)!r} not found (a model .zip, a run folder, or a shipped "
        f"policy: {', '.join(shipped) or 'none shipped'})"
    )


def _config_for(model_path: Path) -> PulslamConfig:
    for folder in (model_path.parent, model_path.parent.parent):
        candidate = folder / CONFIG_FILE
        if candidate.is_file():
            return load_config(candidate)
    raise CheckpointError(
        f"{model_path}: no {CONFIG_FILE} beside it or in its parent folder; the explorer needs "
        "the training config (observation and actions)"
    )


def load_policy(model: str | Path | None = None) -> LoadedPolicy:
    """Rebuild the paper's network from the training config and load the zip's weights only.

    Raises:
        CheckpointError: the file is missing, not an SB3 zip, or its weights do not fit the
            network described by the config.
    """
    from gymnasium import spaces
    from stable_baselines3.common.policies import MultiInputActorCriticPolicy

    from pulslam.policy_net import paper_policy_kwargs
    from pulslam.safezip import load_torch_member

    path = resolve_model(model)
    cfg = _config_for(path)
    # Sizes and ratio checked from the zip directory before inflating (pulslam.safezip).
    state = load_torch_member(path, "policy.pth")
    n = cfg.env.n_beams
    policy = MultiInputActorCriticPolicy(
        observation_space(cfg), spaces.Discrete(len(action_commands(cfg))), lambda _: 0.0,
        **paper_policy_kwargs(cfg.train.hidden),
    )
    try:
        policy.load_state_dict(state, strict=True)
    except (RuntimeError, TypeError) as err:
        raise CheckpointError(
            f"{path}: weights do not fit the network of its config "
            f"(n_beams={n}, hidden={cfg.train.hidden}): {str(err).splitlines()[0]}"
        ) from None
    policy.set_training_mode(False)
    return LoadedPolicy(policy=policy, config=cfg, source=path)


class PolicyExplorer:
    """Drive an ``ExplorationRun`` with a trained policy (see the module notes).

    Observation, action → command and LSD are the :class:`pulslam.agent.Agent` the
    environment uses, built from the policy's training config, so an episode here equals the
    same episode through :class:`pulslam.env.ExplorationEnv` step by step.

    Args:
        policy: a :class:`LoadedPolicy` (see :func:`load_policy`).
        stop_on: termination reasons that end the episode; ``None`` (default) = every reason
            the environment ends an episode on (LSD's, ``"explored"``, ``"collision"``,
            ``"success"``).
        sample: ``False`` (default): the most probable action, so the same observation always
            gives the same action. ``True``: sample from the policy's action distribution, as
            during training, with a NumPy generator seeded by ``seed`` (reproducible: equal
            seeds give equal rollouts).
        seed: seed of the sampling generator (``sample=True`` only).

    Attributes:
        termination_reason: set when :meth:`command` returns ``None``.
        actions: the actions taken this episode.
        agent: the episode's :class:`~pulslam.agent.Agent`.
    """

    def __init__(
        self,
        policy: LoadedPolicy,
        stop_on: tuple[str, ...] | None = None,
        sample: bool = False,
        seed: int | None = None,
    ) -> None:
        if stop_on is not None:
            unknown = [s for s in stop_on if s not in STOP_REASONS]
            if unknown:
                raise InvalidArgumentError(
                    f"stop_on: unknown reason(s) {unknown}; choose from {list(STOP_REASONS)}"
                )
        self.policy = policy
        self.stop_on = None if stop_on is None else tuple(stop_on)
        self.sample = bool(sample)
        self._rng = np.random.default_rng(seed)
        self.commands = action_commands(policy.config)
        self.termination_reason: str | None = None
        self.actions: list[int] = []
        self.agent: Agent | None = None
        self._observation: dict[str, np.ndarray] | None = None
        self._last_action: int | None = None
        self._last_step = -1

    def reset(self, run: Any) -> None:
        """Start an episode on ``run``: a fresh agent (LSD's ``ε`` from ``run.world``)."""
        self.agent = Agent(self.policy.config, run.world, run.dt)
        outcome = self.agent.reset(run)
        self._observation = outcome.observation
        self.termination_reason = None
        self.actions = []
        self._last_action = None
        self._last_step = int(run.last.step)

    def command(self, run: Any) -> tuple[float, float] | None:
        """``(v, ω)`` of the policy's action, or ``None`` when the agent ends the episode."""
        agent = self.agent
        if agent is None:
            raise InvalidArgumentError("PolicyExplorer.command() called before reset()")
        report = run.last
        if self._last_action is not None and int(report.step) != self._last_step:
            self._last_step = int(report.step)
            outcome = agent.step(run, report, self._last_action)
            self._observation = outcome.observation
            if outcome.reason is not None and (
                self.stop_on is None or outcome.reason in self.stop_on
            ):
                self.termination_reason = outcome.reason
                return None
        assert self._observation is not None
        if self.sample:
            probs = self.policy.probabilities(self._observation)
            action = int(self._rng.choice(len(probs), p=probs / probs.sum()))
        else:
            action = self.policy.act(self._observation)
        self.actions.append(action)
        self._last_action = action
        v, omega = agent.command(action)
        return float(v), float(omega)


@register_explorer("policy")
def make_policy_explorer(
    config: Any = None,
    seed: int | None = None,
    model: str | Path | None = None,
    stop_on: tuple[str, ...] | None = None,
    sample: bool = False,
) -> PolicyExplorer:
    """Factory of ``--method policy``: ``model`` = shipped name, run folder or zip (default
    the shipped ``pul`` policy); greedy actions unless ``sample`` (then seeded by ``seed``).
    ``config`` is unused: the policy acts with its own training config."""
    del config
    return PolicyExplorer(load_policy(model), stop_on=None if stop_on is None else tuple(stop_on),
                          sample=sample, seed=seed)

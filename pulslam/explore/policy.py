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
unpickled. The default model is the shipped ``full`` policy (``pulslam/policies/full``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pulslam.config import PulslamConfig, load_config
from pulslam.errors import CheckpointError, InvalidArgumentError
from pulslam.explore.base import latest_scan, register_explorer
from pulslam.observation import coverage_observation, sample_beams

POLICIES_DIR = Path(__file__).resolve().parent.parent / "policies"
"""Shipped trained policies, one folder per variant (``full/``, ``baseline/``, …)."""

DEFAULT_POLICY = "full"
"""The policy ``--method policy`` loads when no model is given."""

MODEL_FILE = "model.zip"
CONFIG_FILE = "config.yaml"
STOP_REASONS: tuple[str, ...] = ("map_stagnation", "lidar_static")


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

    def act(self, lidar: np.ndarray, coverage: float) -> int:
        """The greedy action (0 forward, 1 left, 2 right) for one observation."""
        obs = {
            "lidar": np.asarray(lidar, dtype=np.float32).reshape(1, -1),
            "coverage": np.array([[coverage]], dtype=np.float32),
        }
        action, _ = self.policy.predict(obs, deterministic=True)
        return int(np.asarray(action).reshape(-1)[0])

    def probabilities(self, lidar: np.ndarray, coverage: float) -> np.ndarray:
        """``(3,) float64`` action probabilities of the policy head for one observation."""
        import torch

        obs = {
            "lidar": torch.as_tensor(np.asarray(lidar, dtype=np.float32).reshape(1, -1)),
            "coverage": torch.tensor([[coverage]], dtype=torch.float32),
        }
        with torch.no_grad():
            probs = self.policy.get_distribution(obs).distribution.probs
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
        from pulslam.training.checkpoints import latest_checkpoint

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
    obs_space = spaces.Dict(
        {
            "lidar": spaces.Box(0.0, 1.0, shape=(n,), dtype=np.float32),
            "coverage": spaces.Box(0.0, 1.0, shape=(1,), dtype=np.float32),
        }
    )
    policy = MultiInputActorCriticPolicy(
        obs_space, spaces.Discrete(3), lambda _: 0.0, **paper_policy_kwargs(cfg.train.hidden)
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

    Args:
        policy: a :class:`LoadedPolicy` (see :func:`load_policy`).
        stop_on: LSD detectors that end the episode: ``"map_stagnation"`` (default, eq.
            11–12) and/or ``"lidar_static"`` (eq. 6–10).
        sample: ``False`` (default): the most probable action, so the same observation always
            gives the same action. ``True``: sample from the policy's action distribution, as
            during training, with a NumPy generator seeded by ``seed`` (reproducible: equal
            seeds give equal rollouts).
        seed: seed of the sampling generator (``sample=True`` only).

    Attributes:
        termination_reason: set when :meth:`command` returns ``None``.
        actions: the actions taken this episode (0 forward, 1 left, 2 right).
    """

    def __init__(
        self,
        policy: LoadedPolicy,
        stop_on: tuple[str, ...] = ("map_stagnation",),
        sample: bool = False,
        seed: int | None = None,
    ) -> None:
        unknown = [s for s in stop_on if s not in STOP_REASONS]
        if unknown:
            raise InvalidArgumentError(
                f"stop_on: unknown LSD detector(s) {unknown}; choose from {list(STOP_REASONS)}"
            )
        self.policy = policy
        self.stop_on = tuple(stop_on)
        self.sample = bool(sample)
        self._rng = np.random.default_rng(seed)
        env = policy.config.env
        self.commands = (
            (env.forward_speed, 0.0),
            (env.forward_speed, env.turn_rate),
            (env.forward_speed, -env.turn_rate),
        )
        self.termination_reason: str | None = None
        self.actions: list[int] = []
        self._lsd: Any = None
        self._last_v: float | None = None
        self._last_step = -1

    def reset(self, run: Any) -> None:
        """Start an episode on ``run``: fresh LSD detectors (their ``ε`` from ``run.world``)."""
        from pulslam.stagnation import LSD

        self._lsd = LSD.from_config(self.policy.config.lsd, run.world, run.dt)
        self.termination_reason = None
        self.actions = []
        self._last_v = None
        self._last_step = -1
        if "lidar_static" in self.stop_on:
            lidar = self._lidar(run)
            self._lsd.lidar.update(self._lsd_vector(run, lidar))

    @staticmethod
    def _scan(run: Any) -> Any:
        scan = latest_scan(run)
        return run.last.scan if scan is None else scan

    def _lidar(self, run: Any) -> np.ndarray:
        scan = self._scan(run)
        env = self.policy.config.env
        return sample_beams(np.asarray(scan.ranges), env.n_beams, env.beam_sampling,
                            float(scan.range_max))

    def _lsd_vector(self, run: Any, lidar: np.ndarray) -> np.ndarray:
        """What eq. 6 compares, as in the env: ``ŝ_t`` or (``lsd.scan = full``) every beam."""
        if self.policy.config.lsd.scan != "full":
            return lidar
        scan = self._scan(run)
        ranges = np.asarray(scan.ranges)
        return sample_beams(ranges, ranges.size, "uniform", float(scan.range_max))

    def command(self, run: Any) -> tuple[float, float] | None:
        """``(v, ω)`` of the policy's action, or ``None`` when LSD declares stagnation."""
        lidar = self._lidar(run)
        report = run.last
        if self._last_v is not None and int(report.step) != self._last_step:
            self._last_step = int(report.step)
            if "map_stagnation" in self.stop_on and self._lsd.map.update(
                float(report.delta_area), float(run.dt), self._last_v
            ):
                self.termination_reason = "map_stagnation"
                return None
            if "lidar_static" in self.stop_on and self._lsd.lidar.update(
                self._lsd_vector(run, lidar)
            ):
                self.termination_reason = "lidar_static"
                return None
        coverage = coverage_observation(run, self.policy.config.env.coverage_ratio)
        if self.sample:
            probs = self.policy.probabilities(lidar, coverage)
            action = int(self._rng.choice(len(probs), p=probs / probs.sum()))
        else:
            action = self.policy.act(lidar, coverage)
        self.actions.append(action)
        v, omega = self.commands[action]
        self._last_v = float(v)
        self._last_step = int(report.step)
        return float(v), float(omega)


@register_explorer("policy")
def make_policy_explorer(
    config: Any = None,
    seed: int | None = None,
    model: str | Path | None = None,
    stop_on: tuple[str, ...] = ("map_stagnation",),
    sample: bool = False,
) -> PolicyExplorer:
    """Factory of ``--method policy``: ``model`` = shipped name, run folder or zip (default
    the shipped ``full`` policy); greedy actions unless ``sample`` (then seeded by ``seed``).
    ``config`` is unused: the policy acts with its own training config."""
    del config
    return PolicyExplorer(load_policy(model), stop_on=tuple(stop_on), sample=sample, seed=seed)

"""Configuration: one pydantic model per component, nested in :class:`PulslamConfig`.

Defaults are the paper's Table 1 and equations. Where the paper is silent or ambiguous the
default is a documented choice (see ``docs/paper-choices.md``). A config is built from the
defaults, then an optional YAML file, then ``key=value`` overrides with dotted keys
(``lsd.alpha=0.95``); every value is validated and a bad one raises :class:`ConfigError`
naming the field.
"""

from __future__ import annotations

import os
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, PositiveInt, ValidationError

from pulslam.errors import ConfigError
from pulslam.explore.config import ExploreConfig
from pulslam.registration import MAX_EPISODE_STEPS
from pulslam.sims.config import SimConfig
from pulslam.slam.config import SlamConfig
from pulslam.yamlio import check_value_types, load_yaml_file, load_yaml_text


class RewardConfig(BaseModel):
    """Reward of eq. 1–2 (``pur``) or of DA-SLAM (``dasl``: eq. 1 without P_t)."""

    model_config = ConfigDict(extra="forbid")

    kind: Literal["pur", "dasl"] = Field(
        "pur",
        json_schema_extra={"source": "paper (Ablation: PUR eq. 1-2; DA-SLAM eq. 1 without P_t)"},
    )
    eta: float = Field(
        1.0, gt=0, description="scale factor η of eq. 1 (Table 1)",
        json_schema_extra={"source": "paper Table 1"},
    )
    efficiency_threshold: float = Field(
        0.001, ge=0, description="η_t threshold of eq. 2",
        json_schema_extra={"source": "paper eq. 2"},
    )
    distance_threshold: float = Field(
        0.001, ge=0, description="d_t threshold of eq. 2, m",
        json_schema_extra={"source": "paper eq. 2"},
    )
    penalty_weight: float = Field(
        0.1, ge=0, description="weight of −d_t in eq. 2",
        json_schema_extra={"source": "paper eq. 2"},
    )
    idle_reward: float = Field(
        0.001, description="eq. 1 second branch",
        json_schema_extra={"source": "paper eq. 1"},
    )
    terminal_reward: float = Field(
        -100.0, description="eq. 1 third branch",
        json_schema_extra={"source": "paper eq. 1"},
    )
    done_first: bool = Field(
        True,
        description="a terminating step gets terminal_reward even if Δc_t > 0 (False: eq. 1's "
        "cases read literally top to bottom)",
        json_schema_extra={"source": "project choice (reading of eq. 1, docs/paper-choices.md)"},
    )
    increment_floor: float = Field(
        0.0, ge=0,
        description="noise floor of Δc_t in eq. 1-2, m²: a step's map increment within ±floor "
        "counts as 0 (0 = the paper's literal Δc_t > 0; sensor noise keeps adding single "
        "cells to a finished map, docs/paper-choices.md)",
        json_schema_extra={"source": "project choice (0 = eq. 1 literal)"},
    )
    uncertainty_scale: float = Field(
        1.0, gt=0,
        description="f_ref of the uncertainty term tanh(η·f_ref / f(Σ)), in the units of f(Σ) "
        "(1 = eq. 1 literally; a D-optimality of a few mm² makes the literal term 1.0 on every "
        "step, docs/paper-choices.md)",
        json_schema_extra={"source": "project choice (1 = eq. 1 literal)"},
    )
    penalised_terminations: list[Literal["collision", "lidar_static", "map_stagnation"]] = Field(
        default_factory=lambda: ["collision", "lidar_static"],
        description="termination reasons that take eq. 1's −100 branch; the others end the "
        "episode with the ordinary reward of the step (default: map stagnation, the "
        "automatic end of exploration, is not punished like a crash; add 'map_stagnation' "
        "for the literal reading 'every done is −100')",
        json_schema_extra={"source": "project choice (reading of eq. 1, docs/paper-choices.md)"},
    )


class LSDConfig(BaseModel):
    """Lightweight Stagnation Detection (eq. 6–12)."""

    model_config = ConfigDict(extra="forbid")

    enabled: bool = Field(
        True,
        json_schema_extra={"source": "paper (on for the method; the dasl variant turns it off)"},
    )
    alpha: float = Field(
        0.98, gt=0, lt=1, description="similarity threshold α (eq. 8)",
        json_schema_extra={"source": "paper Table 1"},
    )
    omega: int = Field(
        10, ge=1, description="continuity threshold Ω (eq. 10), frames",
        json_schema_extra={"source": "paper Table 1"},
    )
    window: float = Field(
        20.0, gt=0, description="stagnation window T (eq. 12), in window_unit",
        json_schema_extra={"source": "paper Table 1"},
    )
    window_unit: Literal["seconds", "steps"] = Field(
        "seconds",
        description="unit of T (Table 1 gives 'Time interval T = 20' without one): simulated "
        "seconds, or control steps like Ω (T·dt seconds: 20 steps = 4 s at dt = 0.2 s)",
        json_schema_extra={"source": "project choice (Table 1 gives no unit; docs/paper-choices)"},
    )
    beta: float = Field(
        0.05, gt=0, description="stagnation threshold factor β (eq. 12)",
        json_schema_extra={"source": "paper Table 1"},
    )
    increment_floor: float = Field(
        0.0, ge=0,
        description="noise floor of Δc_t in the expansion rate of eq. 11, m²: a step's map "
        "increment within ±floor counts as 0 (0 = literal; see reward.increment_floor)",
        json_schema_extra={"source": "project choice (0 = eq. 11 literal)"},
    )
    motion: Literal["now", "window"] = Field(
        "now",
        description="‖v‖ > 0 of eq. 12: the command at t is non-zero ('now', literal) or on "
        "every step of the window ('window')",
        json_schema_extra={"source": "project choice (reading of eq. 12, docs/paper-choices.md)"},
    )
    rate: Literal["window", "step"] = Field(
        "window",
        description="ĉ_τ of eq. 12: the mean expansion rate over the last T seconds "
        "('window': the map grew by less than ε·T in T seconds) or the per-step rate ċ_τ of "
        "eq. 11 ('step': every single step of the window below ε)",
        json_schema_extra={"source": "project choice (reading of eq. 12, docs/paper-choices.md)"},
    )
    lidar_detector: bool = Field(
        True,
        description="end episodes by the lidar static anomaly (eq. 6-10); with 24 beams a "
        "4 cm forward step and a standing robot give the same similarity (0.9993-0.9998 in "
        "env1-env4), so in the simulator, where a stuck robot is a collision, it only fires "
        "falsely (docs/paper-choices.md)",
        json_schema_extra={"source": "paper eq. 6-10 (off is a project option)"},
    )
    reference: Literal["map", "frontier"] = Field(
        "map",
        description="what map stagnation (eq. 11-12) is judged against: the map's growth alone "
        "('map', literal) or also the progress along the path to the nearest reachable "
        "frontier ('frontier': no stagnation while that path shrinks or a new frontier is "
        "chosen, and the episode ends as 'explored' when no reachable frontier is left)",
        json_schema_extra={"source": "paper eq. 11-12 ('frontier' is a project option)"},
    )
    progress_distance: float = Field(
        0.3, gt=0,
        description="reference='frontier': metres the path to the frontier must shrink within "
        "the window T to count as progress",
        json_schema_extra={"source": "project choice"},
    )
    scan: Literal["observation", "full"] = Field(
        "observation",
        description="vector compared by eq. 6: the N-beam observation ŝ_t or the full "
        "normalised scan",
        json_schema_extra={"source": "project choice (reading of eq. 6, docs/paper-choices.md)"},
    )


class EnvConfig(BaseModel):
    """The gymnasium environment (observation, actions, episode end)."""

    model_config = ConfigDict(extra="forbid")

    n_beams: int = Field(
        24, ge=1, le=360, description="N lidar samples in the observation",
        json_schema_extra={"source": "paper Table 1"},
    )
    beam_sampling: Literal["uniform", "min"] = Field(
        "uniform",
        json_schema_extra={"source": "paper ('uniformly sample'; min is a project option)"},
    )
    observation: Literal["paper", "frontier"] = Field(
        "paper",
        description="'paper': [ŝ_t, c_t] (eq. 3); 'frontier': also the bearing and path "
        "distance to the nearest reachable frontier of the SLAM grid (pulslam.guide)",
        json_schema_extra={"source": "paper eq. 3 ('frontier' is a project option, "
                           "docs/agent.md)"},
    )
    actions: Literal["paper", "extended"] = Field(
        "paper",
        description="'paper': forward, left arc, right arc at forward_speed (Table 1); "
        "'extended': also turning in place left/right at spin_rate",
        json_schema_extra={"source": "paper (Action Space; 'extended' is a project option)"},
    )
    forward_speed: float = Field(
        0.2, gt=0, description="m/s of every action",
        json_schema_extra={"source": "paper (Action Space: v = 0.2 m/s)"},
    )
    turn_rate: float = Field(
        0.4, gt=0, description="rad/s of the turn actions",
        json_schema_extra={"source": "paper (Action Space)"},
    )
    spin_rate: float = Field(
        0.8, gt=0, description="rad/s of the in-place turns of actions='extended'",
        json_schema_extra={"source": "project choice"},
    )
    shield: bool = Field(
        False,
        description="a safety layer under the policy: an action whose motion over "
        "shield_horizon would bring the footprint within shield_margin of a lidar return "
        "becomes an in-place turn towards the frontier guide's path (else the more open "
        "side); actions='extended' only",
        json_schema_extra={"source": "project choice (off = the paper)"},
    )
    shield_margin: float = Field(
        0.05, ge=0, description="m beyond the footprint the shield keeps from lidar returns",
        json_schema_extra={"source": "project choice"},
    )
    shield_horizon: float = Field(
        0.4, gt=0, description="s of the commanded motion the shield checks ahead",
        json_schema_extra={"source": "project choice"},
    )
    guide_lookahead: float = Field(
        0.6, gt=0, description="observation='frontier': m along the path to the bearing point",
        json_schema_extra={"source": "project choice"},
    )
    guide_range: float = Field(
        5.0, gt=0,
        description="observation='frontier': path distance (m) that maps to 1 in the observation",
        json_schema_extra={"source": "project choice"},
    )
    max_episode_steps: int = Field(
        MAX_EPISODE_STEPS, ge=1, description="TimeLimit (Table 1)",
        json_schema_extra={"source": "paper Table 1"},
    )
    success_coverage: float | None = Field(
        None, gt=0, le=1, description="off, as in the paper",
        json_schema_extra={"source": "project choice (off, as in the paper)"},
    )
    start: Literal["world", "random"] = Field(
        "world",
        description="start pose of each reset: the world's start pose ('world', the paper) or "
        "a uniformly random free pose and heading ('random', domain randomisation for "
        "training), seeded by reset(seed=)",
        json_schema_extra={"source": "project choice (the paper does not say)"},
    )
    world_episodes: int = Field(
        1, ge=1,
        description="with a world distribution: consecutive episodes on each drawn world "
        "(each with its own start); > 1 spreads the cost of generating a world",
        json_schema_extra={"source": "project choice"},
    )
    random_start_clearance: float = Field(
        0.4, gt=0, description="'random' starts keep at least this many metres from obstacles",
        json_schema_extra={"source": "project choice"},
    )
    coverage_ratio: Literal["known", "free"] = Field(
        "known",
        description="c_t of the observation: SLAM known area / free area ('known', the paper's "
        "'map coverage ratio'; walls count, so it saturates at 1 before the map is complete) "
        "or SLAM cells marked free / free area ('free')",
        json_schema_extra={"source": "paper ('map coverage ratio'; free is a project option)"},
    )
    collision_clearance: float = Field(
        0.0, ge=0,
        description="a step that brings the footprint within this many metres of an obstacle "
        "ends the episode as a collision (training safety margin; 0 = contact only)",
        json_schema_extra={"source": "project choice (0 = contact)"},
    )


class MetricsConfig(BaseModel):
    """How episode metrics are measured (the paper does not define them exactly)."""

    model_config = ConfigDict(extra="forbid")

    completeness: Literal["observed", "free"] = Field(
        "observed",
        description=(
            "map completeness = share of the world's true free cells the SLAM map has "
            "observed ('observed', any state) or marks free ('free', stricter: the 5 cm "
            "cells straddling a wall face count as missed)"
        ),
        json_schema_extra={"source": "project choice (the paper does not define it)"},
    )


class TrainConfig(BaseModel):
    """PPO hyperparameters: Table 1 where it gives them, else stable-baselines3 defaults."""

    model_config = ConfigDict(extra="forbid")

    total_timesteps: int = Field(
        350_000, ge=1, description="Table 1 'training iteration'",
        json_schema_extra={"source": "paper Table 1"},
    )
    batch_size: int = Field(
        64, ge=1, description="Table 1",
        json_schema_extra={"source": "paper Table 1"},
    )
    gamma: float = Field(
        0.99, gt=0, le=1, description="Table 1",
        json_schema_extra={"source": "paper Table 1"},
    )
    learning_rate: float = Field(
        3e-4, gt=0, description="Table 1",
        json_schema_extra={"source": "paper Table 1"},
    )
    learning_rate_schedule: Literal["constant", "linear"] = Field(
        "constant",
        description="'constant' (Table 1 gives one value) or 'linear': from learning_rate "
        "down to 0 at total_timesteps (the RL Zoo's 'lin_' schedules; steadier late policies)",
        json_schema_extra={"source": "project choice (constant: Table 1 gives one value)"},
    )
    n_steps: int = Field(
        2048, ge=1, description="SB3 default (not in Table 1)",
        json_schema_extra={"source": "stable-baselines3 default"},
    )
    n_epochs: int = Field(
        10, ge=1, description="SB3 default (not in Table 1)",
        json_schema_extra={"source": "stable-baselines3 default"},
    )
    clip_range: float = Field(
        0.2, gt=0, description="SB3 default (not in Table 1)",
        json_schema_extra={"source": "stable-baselines3 default"},
    )
    ent_coef: float = Field(
        0.0, ge=0, description="SB3 default (not in Table 1)",
        json_schema_extra={"source": "stable-baselines3 default"},
    )
    ent_coef_schedule: Literal["constant", "linear"] = Field(
        "constant",
        description="'constant' (SB3) or 'linear': from ent_coef at the start to "
        "ent_coef_final at total_timesteps, set before each PPO update (explore early, "
        "act near-greedily late)",
        json_schema_extra={"source": "project choice (constant = SB3)"},
    )
    ent_coef_final: float = Field(
        0.0, ge=0, description="entropy coefficient at total_timesteps of the 'linear' schedule",
        json_schema_extra={"source": "project choice"},
    )
    gae_lambda: float = Field(
        0.95, gt=0, le=1, description="SB3 default (not in Table 1)",
        json_schema_extra={"source": "stable-baselines3 default"},
    )
    vf_coef: float = Field(
        0.5, ge=0, description="SB3 default (not in Table 1)",
        json_schema_extra={"source": "stable-baselines3 default"},
    )
    max_grad_norm: float = Field(
        0.5, gt=0, description="SB3 default (not in Table 1)",
        json_schema_extra={"source": "stable-baselines3 default"},
    )
    hidden: list[PositiveInt] = Field(
        default_factory=lambda: [64, 64], min_length=1, description="shared tanh backbone widths",
        json_schema_extra={"source": "paper (Neural Networks: two 64-unit tanh layers)"},
    )
    checkpoint_every: int = Field(
        10_000, ge=1, description="env steps between checkpoints (taken at rollout boundaries)",
        json_schema_extra={"source": "project choice"},
    )
    keep_checkpoints: int = Field(
        3, ge=1, description="most recent checkpoints kept on disk",
        json_schema_extra={"source": "project choice"},
    )
    eval_every: int = Field(
        10_000, ge=0,
        description="env steps between greedy evaluations in the training world (taken at "
        "rollout boundaries; best one kept as best_model.zip); 0 = off",
        json_schema_extra={"source": "project choice"},
    )
    pretrain_steps: int = Field(
        0, ge=0,
        description="env steps of frontier-explorer demonstrations cloned into the policy "
        "before PPO (pulslam.training.pretrain); 0 = off (the paper trains from scratch)",
        json_schema_extra={"source": "project choice (0 = the paper)"},
    )
    pretrain_epochs: int = Field(
        10, ge=1, description="passes of behaviour cloning over the demonstrations",
        json_schema_extra={"source": "project choice"},
    )
    pretrain_teacher: Literal["frontier", "guide"] = Field(
        "frontier",
        description="who is imitated: 'frontier' = the frontier explorer's commands, 'guide' "
        "= a fixed rule on the agent's own frontier-guide observation "
        "(pulslam.training.teachers)",
        json_schema_extra={"source": "project choice"},
    )
    dagger_rounds: int = Field(
        0, ge=0,
        description="DAgger rounds after the cloning: the policy drives, the teacher labels "
        "the states it visits, the policy is fitted again on all data; 0 = off",
        json_schema_extra={"source": "project choice"},
    )
    dagger_steps: int = Field(
        20_000, ge=1, description="env steps driven by the policy in each DAgger round",
        json_schema_extra={"source": "project choice"},
    )
    init_policy: str | None = Field(
        None,
        description="an SB3 policy zip (e.g. another run's pretrained_model.zip) whose "
        "weights PPO starts from instead of a warm start of its own; None = off",
        json_schema_extra={"source": "project choice"},
    )
    eval_world: str | None = Field(
        None,
        description="world (or world source, e.g. 'generated:all:validation') of the greedy "
        "evaluations; None = the training world",
        json_schema_extra={"source": "project choice"},
    )
    eval_episodes: int = Field(
        2, ge=1, description="greedy episodes per evaluation",
        json_schema_extra={"source": "project choice"},
    )
    eval_max_steps: int = Field(
        2000, ge=1, description="step cap of one evaluation episode",
        json_schema_extra={"source": "project choice"},
    )


class PulslamConfig(BaseModel):
    """Root configuration of a run."""

    model_config = ConfigDict(extra="forbid")

    sim: SimConfig = SimConfig()
    slam: SlamConfig = SlamConfig()
    reward: RewardConfig = RewardConfig()
    lsd: LSDConfig = LSDConfig()
    env: EnvConfig = EnvConfig()
    explore: ExploreConfig = ExploreConfig()
    metrics: MetricsConfig = MetricsConfig()
    train: TrainConfig = TrainConfig()


def _format_validation_error(err: ValidationError, source: str) -> str:
    first = err.errors()[0]
    field = ".".join(str(p) for p in first["loc"]) or "<root>"
    value = first.get("input")
    shown = repr(value) if not isinstance(value, dict) else "{…}"
    return f"{source}: field {field!r} = {shown}: {first['msg']}"


def _parse_override(item: str) -> tuple[list[str], Any]:
    if "=" not in item:
        raise ConfigError(f"override {item!r} must look like key=value (e.g. lsd.alpha=0.95)")
    key, raw = item.split("=", 1)
    parts = [p for p in key.strip().split(".") if p]
    if not parts:
        raise ConfigError(f"override {item!r} has an empty key")
    value = load_yaml_text(raw, source=f"override {key!r}") if raw.strip() else ""
    return parts, value


def _apply_override(data: dict[str, Any], parts: list[str], value: Any, item: str) -> None:
    node: Any = data
    model: Any = PulslamConfig
    for depth, part in enumerate(parts):
        fields = getattr(model, "model_fields", None)
        if fields is None or part not in fields:
            known = ", ".join(sorted(fields)) if fields else "(no sub-fields)"
            where = ".".join(parts[:depth]) or "<root>"
            raise ConfigError(f"unknown config key {'.'.join(parts)!r} in {item!r}; "
                              f"keys under {where}: {known}")
        if depth == len(parts) - 1:
            node[part] = value
            return
        annotation = fields[part].annotation
        model = annotation
        node = node.setdefault(part, {})
        if not isinstance(node, dict):
            raise ConfigError(f"config key {'.'.join(parts[: depth + 1])!r} is not a section")


def load_config(
    path: str | os.PathLike[str] | None = None,
    overrides: list[str] | tuple[str, ...] = (),
    base: dict[str, Any] | None = None,
) -> PulslamConfig:
    """Build a validated config from defaults, an optional YAML file and ``key=value`` overrides.

    Args:
        path: a YAML file whose top level mirrors :class:`PulslamConfig` (sections ``sim``,
            ``slam``, ``reward``, ``lsd``, ``env``, ``explore``, ``train``).
        overrides: ``"section.field=value"`` strings; values are parsed as YAML scalars.
        base: a dict applied before the file (e.g. a variant's preset).
    """
    if isinstance(overrides, str):
        raise ConfigError(f"overrides must be a list of 'key=value' strings, got the string "
                          f"{overrides!r}")
    data: dict[str, Any] = _deep_copy(base or {})
    source = "config"
    if path is not None:
        loaded = load_yaml_file(path)
        source = str(path)
        if loaded is None:
            loaded = {}
        if not isinstance(loaded, dict):
            raise ConfigError(f"{path}: top level must be a mapping of sections, "
                              f"got {type(loaded).__name__}")
        deep_merge(data, loaded)
    for item in overrides:
        parts, value = _parse_override(item)
        _apply_override(data, parts, value, item)
    try:
        config = PulslamConfig.model_validate(data)
    except ValidationError as err:
        raise ConfigError(_format_validation_error(err, source)) from None
    check_value_types(data, config.model_dump(), source)  # no true-as-1.0, no inf/NaN
    return config


def _deep_copy(d: dict[str, Any]) -> dict[str, Any]:
    return {k: _deep_copy(v) if isinstance(v, dict) else v for k, v in d.items()}


def deep_merge(into: dict[str, Any], new: dict[str, Any]) -> None:
    """Merge mapping ``new`` into ``into`` in place; nested mappings merge, other values replace."""
    for key, value in new.items():
        if isinstance(value, dict) and isinstance(into.get(key), dict):
            deep_merge(into[key], value)
        else:
            into[key] = value

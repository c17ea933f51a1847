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

from pydantic import Field, PositiveInt, ValidationError

from pulslam.config_fields import (
    PAPER_TABLE_1,
    SB3_DEFAULT,
    Section,
    project_choice,
    sourced,
)
from pulslam.errors import ConfigError
from pulslam.explore.config import ExploreConfig
from pulslam.registration import MAX_EPISODE_STEPS
from pulslam.sims.config import SimConfig
from pulslam.slam.config import SlamConfig
from pulslam.yamlio import check_value_types, load_yaml_file, load_yaml_text


class RewardConfig(Section):
    """Reward of eq. 1–2 (``pur``) or of DA-SLAM (``dasl``: eq. 1 without P_t)."""

    kind: Literal["pur", "dasl"] = sourced(
        "pur", "paper (Ablation: PUR eq. 1-2; DA-SLAM eq. 1 without P_t)",
    )
    eta: float = sourced(1.0, PAPER_TABLE_1, "scale factor η of eq. 1 (Table 1)", gt=0)
    efficiency_threshold: float = sourced(0.001, "paper eq. 2", "η_t threshold of eq. 2", ge=0)
    distance_threshold: float = sourced(0.001, "paper eq. 2", "d_t threshold of eq. 2, m", ge=0)
    penalty_weight: float = sourced(0.1, "paper eq. 2", "weight of −d_t in eq. 2", ge=0)
    idle_reward: float = sourced(0.001, "paper eq. 1", "eq. 1 second branch")
    terminal_reward: float = sourced(-100.0, "paper eq. 1", "eq. 1 third branch")
    done_first: bool = sourced(
        True, "project choice (reading of eq. 1, docs/paper-choices.md)",
        "a terminating step gets terminal_reward even if Δc_t > 0 (False: eq. 1's "
        "cases read literally top to bottom)",
    )
    increment_floor: float = sourced(
        0.0, "project choice (0 = eq. 1 literal)",
        "noise floor of Δc_t in eq. 1-2, m²: a step's map increment within ±floor "
        "counts as 0 (0 = the paper's literal Δc_t > 0; sensor noise keeps adding single "
        "cells to a finished map, docs/paper-choices.md)",
        ge=0,
    )
    uncertainty_scale: float = sourced(
        1.0, "project choice (1 = eq. 1 literal)",
        "f_ref of the uncertainty term tanh(η·f_ref / f(Σ)), in the units of f(Σ) "
        "(1 = eq. 1 literally; a D-optimality of a few mm² makes the literal term 1.0 on every "
        "step, docs/paper-choices.md)",
        gt=0,
    )
    penalised_terminations: list[Literal["collision", "lidar_static", "map_stagnation"]] = Field(
        default_factory=lambda: ["collision", "lidar_static"],
        description="termination reasons that take eq. 1's −100 branch; the others end the "
        "episode with the ordinary reward of the step (default: map stagnation, the "
        "automatic end of exploration, is not punished like a crash; add 'map_stagnation' "
        "for the literal reading 'every done is −100')",
        json_schema_extra={"source": "project choice (reading of eq. 1, docs/paper-choices.md)"},
    )


class LSDConfig(Section):
    """Lightweight Stagnation Detection (eq. 6–12)."""

    enabled: bool = sourced(True, "paper (on for the method; the dasl variant turns it off)")
    alpha: float = sourced(0.98, PAPER_TABLE_1, "similarity threshold α (eq. 8)", gt=0, lt=1)
    omega: int = sourced(10, PAPER_TABLE_1, "continuity threshold Ω (eq. 10), frames", ge=1)
    window: float = sourced(
        20.0, PAPER_TABLE_1, "stagnation window T (eq. 12), in window_unit", gt=0,
    )
    window_unit: Literal["seconds", "steps"] = sourced(
        "seconds", "project choice (Table 1 gives no unit; docs/paper-choices)",
        "unit of T (Table 1 gives 'Time interval T = 20' without one): simulated "
        "seconds, or control steps like Ω (T·dt seconds: 20 steps = 4 s at dt = 0.2 s)",
    )
    beta: float = sourced(0.05, PAPER_TABLE_1, "stagnation threshold factor β (eq. 12)", gt=0)
    increment_floor: float = sourced(
        0.0, "project choice (0 = eq. 11 literal)",
        "noise floor of Δc_t in the expansion rate of eq. 11, m²: a step's map "
        "increment within ±floor counts as 0 (0 = literal; see reward.increment_floor)",
        ge=0,
    )
    motion: Literal["now", "window"] = sourced(
        "now", "project choice (reading of eq. 12, docs/paper-choices.md)",
        "‖v‖ > 0 of eq. 12: the command at t is non-zero ('now', literal) or on "
        "every step of the window ('window')",
    )
    rate: Literal["window", "step"] = sourced(
        "window", "project choice (reading of eq. 12, docs/paper-choices.md)",
        "ĉ_τ of eq. 12: the mean expansion rate over the last T seconds "
        "('window': the map grew by less than ε·T in T seconds) or the per-step rate ċ_τ of "
        "eq. 11 ('step': every single step of the window below ε)",
    )
    lidar_detector: bool = sourced(
        True, "paper eq. 6-10 (off is a project option)",
        "end episodes by the lidar static anomaly (eq. 6-10); with 24 beams a "
        "4 cm forward step and a standing robot give the same similarity (0.9993-0.9998 in "
        "env1-env4), so in the simulator, where a stuck robot is a collision, it only fires "
        "falsely (docs/paper-choices.md)",
    )
    reference: Literal["map", "frontier"] = sourced(
        "map", "paper eq. 11-12 ('frontier' is a project option)",
        "what map stagnation (eq. 11-12) is judged against: the map's growth alone "
        "('map', literal) or also the progress along the path to the nearest reachable "
        "frontier ('frontier': no stagnation while that path shrinks or a new frontier is "
        "chosen, and the episode ends as 'explored' when no reachable frontier is left)",
    )
    progress_distance: float = project_choice(
        0.3,
        "reference='frontier': metres the path to the frontier must shrink within "
        "the window T to count as progress",
        gt=0,
    )
    progress_route_changes: bool = project_choice(
        True,
        "reference='frontier': a replan that lengthens the path to the same goal by more than "
        "progress_distance counts as a new route, like a new goal (false: the longer path "
        "erases the progress driven along the old route and LSD may end the episode at once)",
    )
    scan: Literal["observation", "full"] = sourced(
        "observation", "project choice (reading of eq. 6, docs/paper-choices.md)",
        "vector compared by eq. 6: the N-beam observation ŝ_t or the full "
        "normalised scan",
    )


class EnvConfig(Section):
    """The gymnasium environment (observation, actions, episode end)."""

    n_beams: int = sourced(24, PAPER_TABLE_1, "N lidar samples in the observation", ge=1, le=360)
    beam_sampling: Literal["uniform", "min"] = sourced(
        "uniform", "paper ('uniformly sample'; min is a project option)",
    )
    observation: Literal["paper", "frontier"] = sourced(
        "paper", "paper eq. 3 ('frontier' is a project option, docs/agent.md)",
        "'paper': [ŝ_t, c_t] (eq. 3); 'frontier': also the bearing and path "
        "distance to the nearest reachable frontier of the SLAM grid (pulslam.guide)",
    )
    actions: Literal["paper", "extended"] = sourced(
        "paper", "paper (Action Space; 'extended' is a project option)",
        "'paper': forward, left arc, right arc at forward_speed (Table 1); "
        "'extended': also turning in place left/right at spin_rate",
    )
    forward_speed: float = sourced(
        0.2, "paper (Action Space: v = 0.2 m/s)", "m/s of every action", gt=0,
    )
    turn_rate: float = sourced(0.4, "paper (Action Space)", "rad/s of the turn actions", gt=0)
    spin_rate: float = project_choice(
        0.8, "rad/s of the in-place turns of actions='extended'", gt=0,
    )
    shield: bool = sourced(
        False, "project choice (off = the paper)",
        "a safety layer under the policy: an action whose motion over "
        "shield_horizon would bring the footprint within shield_margin of a lidar return "
        "becomes an in-place turn towards the frontier guide's path (else the more open "
        "side); actions='extended' only",
    )
    shield_margin: float = project_choice(
        0.05, "m beyond the footprint the shield keeps from lidar returns", ge=0,
    )
    shield_horizon: float = project_choice(
        0.4, "s of the commanded motion the shield checks ahead", gt=0,
    )
    shield_sticky: bool = project_choice(
        True, "the shield keeps the turn direction it chose while it keeps refusing, "
        "instead of choosing again each step (false: the guide's bearing sign each step, "
        "which can flip each step when the path lies straight ahead and the robot dithers)",
    )
    shield_intent: bool = project_choice(
        True, "a run of refusals chooses its turn again when the policy changes its action: a "
        "refused arc turns in place its own way (the policy's intent), a refused straight "
        "towards the guide's path (false: the run keeps the turn its first refusal chose, "
        "which after a refused straight can spin the robot a full turn away from the arc the "
        "policy asks for)",
    )
    shield_receding: bool = project_choice(
        True, "inside the margin the shield refuses only motions that bring the footprint "
        "closer to a return than it is now (by more than shield_tolerance), down to the floor "
        "footprint + collision_clearance + shield_tolerance (false: every motion ending inside "
        "the margin, so a robot that is within it along a wall can only turn in place)",
    )
    shield_tolerance: float = project_choice(
        0.01, "m a motion may come closer to the returns and still count as keeping its "
        "clearance (range noise: the nearest return changes from beam to beam)", ge=0,
    )
    guide_lookahead: float = project_choice(
        0.6, "observation='frontier': m along the path to the bearing point", gt=0,
    )
    guide_range: float = project_choice(
        5.0, "observation='frontier': path distance (m) that maps to 1 in the observation", gt=0,
    )
    max_episode_steps: int = sourced(MAX_EPISODE_STEPS, PAPER_TABLE_1, "TimeLimit (Table 1)", ge=1)
    success_coverage: float | None = sourced(
        None, "project choice (off, as in the paper)", "off, as in the paper", gt=0, le=1,
    )
    start: Literal["world", "random"] = sourced(
        "world", "project choice (the paper does not say)",
        "start pose of each reset: the world's start pose ('world', the paper) or "
        "a uniformly random free pose and heading ('random', domain randomisation for "
        "training), seeded by reset(seed=)",
    )
    world_episodes: int = project_choice(
        1,
        "with a world distribution: consecutive episodes on each drawn world "
        "(each with its own start); > 1 spreads the cost of generating a world",
        ge=1,
    )
    random_start_clearance: float = project_choice(
        0.4, "'random' starts keep at least this many metres from obstacles", gt=0,
    )
    coverage_ratio: Literal["known", "free"] = sourced(
        "known", "paper ('map coverage ratio'; free is a project option)",
        "c_t of the observation: SLAM known area / free area ('known', the paper's "
        "'map coverage ratio'; walls count, so it saturates at 1 before the map is complete) "
        "or SLAM cells marked free / free area ('free')",
    )
    collision_clearance: float = sourced(
        0.0, "project choice (0 = contact)",
        "a step that brings the footprint within this many metres of an obstacle "
        "ends the episode as a collision (training safety margin; 0 = contact only)",
        ge=0,
    )


class MetricsConfig(Section):
    """How episode metrics are measured (the paper does not define them exactly)."""

    completeness: Literal["observed", "free"] = sourced(
        "observed", "project choice (the paper does not define it)",
        "map completeness = share of the world's true free cells the SLAM map has "
        "observed ('observed', any state) or marks free ('free', stricter: the 5 cm "
        "cells straddling a wall face count as missed)",
    )


def _sb3_default(default: Any, **bounds: Any) -> Any:
    """A PPO hyperparameter Table 1 does not give: stable-baselines3's default."""
    return sourced(default, SB3_DEFAULT, "SB3 default (not in Table 1)", **bounds)


class TrainConfig(Section):
    """PPO hyperparameters: Table 1 where it gives them, else stable-baselines3 defaults."""

    total_timesteps: int = sourced(350_000, PAPER_TABLE_1, "Table 1 'training iteration'", ge=1)
    batch_size: int = sourced(64, PAPER_TABLE_1, "Table 1", ge=1)
    gamma: float = sourced(0.99, PAPER_TABLE_1, "Table 1", gt=0, le=1)
    learning_rate: float = sourced(3e-4, PAPER_TABLE_1, "Table 1", gt=0)
    learning_rate_schedule: Literal["constant", "linear"] = sourced(
        "constant", "project choice (constant: Table 1 gives one value)",
        "'constant' (Table 1 gives one value) or 'linear': from learning_rate "
        "down to 0 at total_timesteps (the RL Zoo's 'lin_' schedules; steadier late policies)",
    )
    n_steps: int = _sb3_default(2048, ge=1)
    rollout: Literal["lockstep", "async"] = sourced(
        "async", "project choice (SB3 collects in lock-step)",
        "how a rollout steps the envs: 'lockstep' (SB3: all envs take step t, then t + 1; "
        "actions from torch's global random stream) or 'async' (each env steps as soon as "
        "its previous step is back, actions from the env's own seeded stream; same PPO, "
        "faster when steps vary in cost: pulslam.training.async_rollout)",
    )
    n_epochs: int = _sb3_default(10, ge=1)
    clip_range: float = _sb3_default(0.2, gt=0)
    ent_coef: float = _sb3_default(0.0, ge=0)
    ent_coef_schedule: Literal["constant", "linear"] = sourced(
        "constant", "project choice (constant = SB3)",
        "'constant' (SB3) or 'linear': from ent_coef at the start to "
        "ent_coef_final at total_timesteps, set before each PPO update (explore early, "
        "act near-greedily late)",
    )
    ent_coef_final: float = project_choice(
        0.0, "entropy coefficient at total_timesteps of the 'linear' schedule", ge=0,
    )
    gae_lambda: float = _sb3_default(0.95, gt=0, le=1)
    vf_coef: float = _sb3_default(0.5, ge=0)
    max_grad_norm: float = _sb3_default(0.5, gt=0)
    hidden: list[PositiveInt] = Field(
        default_factory=lambda: [64, 64], min_length=1, description="shared tanh backbone widths",
        json_schema_extra={"source": "paper (Neural Networks: two 64-unit tanh layers)"},
    )
    checkpoint_every: int = project_choice(
        10_000, "env steps between checkpoints (taken at rollout boundaries)", ge=1,
    )
    keep_checkpoints: int = project_choice(3, "most recent checkpoints kept on disk", ge=1)
    eval_every: int = project_choice(
        10_000,
        "env steps between greedy evaluations in the training world (taken at "
        "rollout boundaries; best one kept as best_model.zip); 0 = off",
        ge=0,
    )
    pretrain_steps: int = sourced(
        0, "project choice (0 = the paper)",
        "env steps of frontier-explorer demonstrations cloned into the policy "
        "before PPO (pulslam.training.pretrain); 0 = off (the paper trains from scratch)",
        ge=0,
    )
    pretrain_epochs: int = project_choice(
        10, "passes of behaviour cloning over the demonstrations", ge=1,
    )
    pretrain_teacher: Literal["frontier", "guide"] = project_choice(
        "frontier",
        "who is imitated: 'frontier' = the frontier explorer's commands, 'guide' "
        "= a fixed rule on the agent's own frontier-guide observation "
        "(pulslam.training.teachers)",
    )
    dagger_rounds: int = project_choice(
        0,
        "DAgger rounds after the cloning: the policy drives, the teacher labels "
        "the states it visits, the policy is fitted again on all data; 0 = off",
        ge=0,
    )
    dagger_steps: int = project_choice(
        20_000, "env steps driven by the policy in each DAgger round", ge=1,
    )
    init_policy: str | None = project_choice(
        None,
        "an SB3 policy zip (e.g. another run's pretrained_model.zip) whose "
        "weights PPO starts from instead of a warm start of its own; None = off",
    )
    eval_world: str | None = project_choice(
        None,
        "world (or world source, e.g. 'generated:all:validation') of the greedy "
        "evaluations; None = the training world",
    )
    eval_episodes: int = project_choice(2, "greedy episodes per evaluation", ge=1)
    eval_max_steps: int = project_choice(2000, "step cap of one evaluation episode", ge=1)


class PulslamConfig(Section):
    """Root configuration of a run."""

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

"""Where each config value comes from: the default's source and the layer that set the value.

Each field's default has a source, kept beside the field as
``Field(..., json_schema_extra={"source": "paper Table 1"})``. Fields without an explicit one
are classified from their description (Table 1, a datasheet, stable-baselines3); anything
else is a project choice (the choices that matter are in ``docs/paper-choices.md``).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel

_HINTS = (
    ("Table 1", "paper Table 1"),
    ("SB3 default", "stable-baselines3 default"),
    ("TurtleBot3", "TurtleBot3 Burger datasheet"),
    ("LDS-01", "LDS-01 lidar datasheet"),
    ("KISS-ICP", "KISS-ICP default"),
    ("explore_lite", "ROS explore_lite (explore.launch)"),
)


EXPERIMENT_OPTIONS: dict[str, str] = {
    "reward.increment_floor": "reward noise floor; it stopped env1 from being learned "
    "(docs/experiments/2026-12-17-map-creep-shipped-pul.md)",
    "lsd.rate": "'step': the per-step rule of the first policies "
    "(docs/experiments/2026-12-14-ablation-literal.md)",
    "lsd.scan": "'full' scan for eq. 6 (docs/experiments/2026-12-17-map-creep-shipped-pul.md)",
    "env.coverage_ratio": "'free' coverage (docs/experiments/2026-12-17-entropy-bonus.md)",
    "env.success_coverage": "success termination, off in the paper",
    "train.learning_rate_schedule": "'linear' decay froze mediocre policies "
    "(docs/experiments/2026-12-17-entropy-bonus.md)",
    "train.ent_coef_schedule": "'linear' entropy decay "
    "(docs/experiments/2026-12-17-entropy-schedules-random-starts.md)",
    "train.ent_coef_final": "end value of the 'linear' entropy schedule",
    "metrics.completeness": "'free': the stricter completeness",
}
"""Options kept for experiments that no shipped policy or preset changes from its default:
dotted key → what it was for. ``pulslam config show`` marks them; old configs that set them
still load. ``tests/test_config_presets.py`` checks that no shipped policy uses one."""


@dataclass(frozen=True)
class FieldRow:
    """One leaf of a config.

    Attributes:
        key: dotted path (``lsd.alpha``).
        value: the effective value.
        default: the built-in default.
        source: where the default comes from (``paper Table 1``, ``paper eq. 2``,
            ``stable-baselines3 default``, ``project choice``, …).
        set_by: the layer that set the effective value: ``default``, ``variant``,
            ``preset``, ``file`` or ``--set``.
        description: the field's description.
    """

    key: str
    value: Any
    default: Any
    source: str
    set_by: str
    description: str


def field_source(model: type[BaseModel], name: str) -> str:
    """The source of the default of ``model``'s field ``name``."""
    info = model.model_fields[name]
    extra = info.json_schema_extra
    if isinstance(extra, dict) and isinstance(extra.get("source"), str):
        return str(extra["source"])
    text = info.description or ""
    for hint, source in _HINTS:
        if hint in text:
            return source
    return "project choice"


def _leaves(model: BaseModel, prefix: str = "") -> list[tuple[str, type[BaseModel], str, Any]]:
    out = []
    for name in type(model).model_fields:
        value = getattr(model, name)
        if isinstance(value, BaseModel):
            out.extend(_leaves(value, f"{prefix}{name}."))
        else:
            out.append((f"{prefix}{name}", type(model), name, value))
    return out


def config_rows(config: BaseModel, layers: list[tuple[str, set[str]]] = ()) -> list[FieldRow]:
    """Every leaf of ``config`` with its default, source and the layer that set it.

    Args:
        config: the effective config.
        layers: ``(layer name, dotted keys it sets)`` from lowest to highest precedence;
            the last layer naming a key (or a section above it) set it.
    """
    defaults = {key: value for key, _, _, value in _leaves(type(config)())}
    rows = []
    for key, model, name, value in _leaves(config):
        set_by = "default"
        for layer, keys in layers:
            if any(key == k or key.startswith(k + ".") for k in keys):
                set_by = layer
        info = model.model_fields[name]
        source = field_source(model, name)
        if key in EXPERIMENT_OPTIONS:
            source = f"{source} [experiment option]"
        rows.append(FieldRow(key, value, defaults.get(key), source, set_by,
                             info.description or ""))
    return rows


def file_digest(path: str | Path) -> str:
    """SHA-256 of a file's bytes (read in 1 MiB blocks)."""
    h = hashlib.sha256()
    with Path(path).open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def config_digest(config: BaseModel) -> str:
    """SHA-256 of an effective config's content (its JSON dump; not the file it came from).

    Two runs with equal digests ran with the same settings, however the settings were given
    (defaults, preset, file, ``--set``)."""
    return hashlib.sha256(config.model_dump_json().encode()).hexdigest()


def world_digest(world: Any) -> str:
    """SHA-256 of what a loaded world *is*: raster, geometry, free region, start poses, ε."""
    h = hashlib.sha256()
    for array in (world.occupancy, world.free_mask, world.origin, world.start_poses):
        a = np.ascontiguousarray(array)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    h.update(repr((float(world.resolution), float(world.area_env), float(world.t_max),
                   float(world.robot_radius))).encode())
    return h.hexdigest()

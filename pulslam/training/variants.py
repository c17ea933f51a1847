"""The ablation variants (``baseline``, ``lsd``, ``full``) and their config presets.

Presets live in ``pulslam/configs/ppo.yaml`` keyed by variant; a preset is a partial
:class:`~pulslam.config.PulslamConfig` applied under ``--config`` and ``--set``. Each variant
fixes the reward kind and whether LSD is on; :func:`variant_config` refuses overrides that
would silently turn one variant into another.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from pulslam.config import PulslamConfig, load_config
from pulslam.errors import ConfigError, UnknownNameError
from pulslam.yamlio import load_yaml_file

VARIANTS: tuple[str, ...] = ("baseline", "lsd", "full")
"""Variant names in the paper's order (blue, green, red curves)."""

PRESETS_FILE = Path(__file__).resolve().parent.parent / "configs" / "ppo.yaml"
"""The variant presets shipped with the package."""


def load_presets() -> dict[str, dict[str, Any]]:
    """Read ``configs/ppo.yaml``: ``{variant: preset dict}`` (``description`` included)."""
    data = load_yaml_file(PRESETS_FILE)
    variants = data.get("variants") if isinstance(data, dict) else None
    if not isinstance(variants, dict) or set(variants) != set(VARIANTS):
        raise ConfigError(f"pulslam/configs/ppo.yaml must define variants {list(VARIANTS)}")
    return {name: dict(variants[name]) for name in VARIANTS}


def check_variant(name: str) -> str:
    """Return ``name`` if it is a variant, else raise :class:`UnknownNameError` listing them."""
    if name not in VARIANTS:
        raise UnknownNameError(f"unknown variant {name!r}; choose one of {', '.join(VARIANTS)}")
    return name


def variant_preset(name: str) -> dict[str, Any]:
    """The partial config of ``name`` (without its description)."""
    preset = load_presets()[check_variant(name)]
    preset.pop("description", None)
    return preset


def variant_config(
    name: str,
    path: str | os.PathLike[str] | None = None,
    overrides: list[str] | tuple[str, ...] = (),
) -> PulslamConfig:
    """Defaults < variant preset < ``path`` < ``overrides``, validated.

    Raises:
        UnknownNameError: ``name`` is not a variant.
        ConfigError: a bad key or value, or an override of the reward kind / LSD switch that
            the variant fixes.
    """
    preset = variant_preset(name)
    cfg = load_config(path, tuple(overrides), base=preset)
    fixed = {
        "reward.kind": (preset["reward"]["kind"], cfg.reward.kind),
        "lsd.enabled": (preset["lsd"]["enabled"], cfg.lsd.enabled),
    }
    for key, (wanted, got) in fixed.items():
        if wanted != got:
            raise ConfigError(
                f"variant {name!r} fixes {key}={wanted!r} but the config sets {got!r}; "
                f"choose the variant instead ({', '.join(VARIANTS)})"
            )
    return cfg

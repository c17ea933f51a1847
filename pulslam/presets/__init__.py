"""Named presets: each a YAML file in this folder, reproducing a shipped policy's training.

A preset file holds::

    description: one line
    variant: pul | dasl | dasl-lsd     # the agent (pulslam.vocabulary), i.e. reward + LSD
    policy: full                       # optional: the shipped policy folder it reproduces
    aliases: [full]                    # optional: older names that still select it
    config: {lsd: {window_unit: steps}, train: {ent_coef: 0.01}}   # on top of the variant
    run: {world: env1, seed: 1, n_envs: 2, backend: gtsam}          # train's defaults

``pulslam train --preset NAME`` trains with that config and those options (options given on
the command line win; ``--set`` goes on top). ``paper`` is Table 1 taken literally. Adding a
preset is dropping a YAML file here.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pulslam.errors import ConfigError, UnknownNameError
from pulslam.yamlio import load_yaml_file

PRESETS_DIR = Path(__file__).resolve().parent
"""The folder of the shipped preset files."""

_KEYS = {"description", "variant", "policy", "aliases", "config", "run"}
_RUN_KEYS = {"world", "seed", "n_envs", "n_workers", "backend", "timesteps"}


@dataclass(frozen=True)
class Preset:
    """One preset file, parsed.

    Attributes:
        name: the file's stem.
        description: one line.
        variant: agent name (``pul``, ``dasl``, ``dasl-lsd``).
        config: partial config applied on top of the variant's.
        run: defaults of ``pulslam train``'s options (``world``, ``seed``, ``n_envs``,
            ``n_workers``, ``backend``, ``timesteps``).
        policy: shipped policy folder it reproduces, or ``None``.
        aliases: other names that select it.
        path: the file.
    """

    name: str
    description: str
    variant: str
    config: dict[str, Any] = field(default_factory=dict)
    run: dict[str, Any] = field(default_factory=dict)
    policy: str | None = None
    aliases: tuple[str, ...] = ()
    path: Path | None = None


def _files() -> dict[str, Path]:
    return dict(sorted((p.stem, p) for p in PRESETS_DIR.glob("*.yaml")))


def _parse(path: Path) -> Preset:
    from pulslam.vocabulary import AGENTS

    data = load_yaml_file(path, error=ConfigError)
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: a preset must be a mapping")
    unknown = set(data) - _KEYS
    if unknown:
        raise ConfigError(f"{path}: unknown preset keys {sorted(unknown)}; "
                          f"valid: {sorted(_KEYS)}")
    if data.get("variant") not in AGENTS:
        raise ConfigError(f"{path}: field 'variant' = {data.get('variant')!r}; "
                          f"valid: {', '.join(AGENTS)}")
    run = data.get("run") or {}
    if not isinstance(run, dict) or set(run) - _RUN_KEYS:
        raise ConfigError(f"{path}: field 'run' may hold only {sorted(_RUN_KEYS)}")
    config = data.get("config") or {}
    if not isinstance(config, dict):
        raise ConfigError(f"{path}: field 'config' must be a mapping of config sections")
    return Preset(
        name=path.stem, description=str(data.get("description", "")),
        variant=data["variant"], config=config, run=dict(run), policy=data.get("policy"),
        aliases=tuple(data.get("aliases") or ()), path=path,
    )


def preset_names() -> list[str]:
    """Names of the shipped presets, sorted."""
    return sorted(_files())


def load_preset(name: str) -> tuple[Preset, str | None]:
    """``(preset, note)``: the preset called ``name`` (or aliased so), and a note for aliases.

    Raises:
        UnknownNameError: no preset has that name or alias (the message lists them).
    """
    files = _files()
    if name in files:
        return _parse(files[name]), None
    for path in files.values():
        preset = _parse(path)
        if name in preset.aliases:
            return preset, f"preset {name!r} is now called {preset.name!r}"
    raise UnknownNameError(f"unknown preset {name!r}; presets: {', '.join(files)}")


def flatten(config: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": 1}}`` → ``{"a.b": 1}`` (lists stay values)."""
    out: dict[str, Any] = {}
    for key, value in config.items():
        if isinstance(value, dict):
            out.update(flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def preset_overrides(preset: Preset) -> list[str]:
    """The preset's config as ``key=value`` overrides (values in YAML flow syntax)."""
    import yaml

    def flow(value: Any) -> str:
        return yaml.safe_dump(value, default_flow_style=True, width=10**6).strip().removesuffix(
            "\n...").strip()

    return [f"{key}={flow(value)}" for key, value in flatten(preset.config).items()]


def preset_config(
    name: str,
    path: str | os.PathLike[str] | None = None,
    overrides: list[str] | tuple[str, ...] = (),
) -> Any:
    """The validated config of preset ``name``: variant < preset < ``path`` < ``overrides``.

    Raises:
        UnknownNameError: unknown preset.
        ConfigError: a bad key or value (in the preset, the file or the overrides).
    """
    from pulslam.config import deep_merge, load_config
    from pulslam.training.variants import variant_preset
    from pulslam.vocabulary import training_variant

    preset, _ = load_preset(name)
    variant, _ = training_variant(preset.variant)
    base = variant_preset(variant)
    deep_merge(base, preset.config)
    return load_config(path, tuple(overrides), base=base)

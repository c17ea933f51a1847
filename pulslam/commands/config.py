"""``pulslam config show`` (the effective config, where each value comes from) and
``pulslam config presets`` (the named presets)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

config_app = typer.Typer(help="Inspect configs: effective values, their sources, presets.",
                         no_args_is_help=True)


def _format(value: Any) -> str:
    import yaml

    return yaml.safe_dump(value, default_flow_style=True, width=10**6).strip().removesuffix(
        "\n...").strip()


@config_app.command("show")
def show_command(
    preset: Annotated[str | None, typer.Option(help="named preset (pulslam config presets)")] = (
        None),
    config: Annotated[Path | None, typer.Option(help="YAML config file")] = None,
    set_: Annotated[
        list[str] | None, typer.Option("--set", help="config override key=value")
    ] = None,
    changed: Annotated[
        bool, typer.Option("--changed", help="only values that differ from the defaults")
    ] = False,
    as_yaml: Annotated[
        bool, typer.Option("--yaml", help="print the effective config as a YAML config file")
    ] = False,
) -> None:
    """Print the effective config: value, the layer that set it and its default's source.

    Layers, lowest first: default < variant < preset (with --preset) < --config < --set.
    """
    import yaml

    from pulslam.config import load_config
    from pulslam.presets import flatten, load_preset, preset_config
    from pulslam.provenance import config_rows

    overrides = tuple(set_ or ())
    layers: list[tuple[str, set[str]]] = []
    if preset is not None:
        from pulslam.training.variants import variant_preset
        from pulslam.vocabulary import training_variant

        chosen, note = load_preset(preset)
        if note:
            typer.echo(f"note: {note}", err=True)
        cfg = preset_config(chosen.name, config, overrides)
        variant, _ = training_variant(chosen.variant)
        layers.append((f"variant {chosen.variant}", set(flatten(variant_preset(variant)))))
        layers.append((f"preset {chosen.name}", set(flatten(chosen.config))))
    else:
        cfg = load_config(config, overrides)
    if config is not None:
        from pulslam.yamlio import load_yaml_file

        layers.append(("--config", set(flatten(load_yaml_file(config) or {}))))
    layers.append(("--set", {item.split("=", 1)[0].strip() for item in overrides}))
    if as_yaml:
        typer.echo(yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False), nl=False)
        return
    rows = config_rows(cfg, layers)
    if changed:
        rows = [r for r in rows if r.value != r.default]
    width = max((len(r.key) for r in rows), default=10)
    values = [_format(r.value) for r in rows]
    vwidth = min(max((len(v) for v in values), default=5), 28)
    for row, value in zip(rows, values, strict=True):
        was = "" if row.value == row.default else f"  (default {_format(row.default)})"
        typer.echo(f"{row.key:<{width}}  {value:<{vwidth}}  {row.set_by:<14}  "
                   f"{row.source}{was}")


@config_app.command("presets")
def presets_command() -> None:
    """List the named presets (``pulslam train --preset NAME``)."""
    from pulslam.presets import load_preset, preset_names

    for name in preset_names():
        preset, _ = load_preset(name)
        extra = f"  policy: pulslam/policies/{preset.policy}" if preset.policy else ""
        aliases = f"  (also: {', '.join(preset.aliases)})" if preset.aliases else ""
        typer.echo(f"{name:<12} {preset.variant:<9} {preset.description}{extra}{aliases}")


def register(app: typer.Typer) -> None:
    """Add ``pulslam config`` to ``app``."""
    app.add_typer(config_app, name="config")

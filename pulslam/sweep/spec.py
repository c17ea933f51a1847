"""Sweep specs: a YAML file of axes and fixed settings, expanded into a grid of training cells.

A spec looks like::

    name: ablation                 # optional, free text
    description: three variants × three seeds
    fixed:                         # settings every cell shares
      world: env1
      backend: gtsam
      timesteps: 350000
      n_envs: 2
      config: my.yaml              # a config file, relative to the spec file
      set:                         # config overrides, as pulslam train --set key=value
        train.eval_every: 20000
    axes:                          # every combination of these lists is one cell
      variant: [baseline, lsd, full]
      seed: [0, 1, 2]
      set:
        reward.w_path: [0.5, 1.0]  # an override with a list of values is an axis too

Keys of ``fixed`` and ``axes`` (each key in one of the two, never both):

========== ============================================ ==================================
key        value                                        ``pulslam train`` option
========== ============================================ ==================================
variant    ``baseline`` | ``lsd`` | ``full``            ``--variant``
preset     a named training preset                      ``--preset``
seed       integer >= 0                                 ``--seed``
world      a world name or source (``env1``, ``generated:all``) ``--world``
backend    SLAM backend name                            ``--backend``
timesteps  integer >= 1                                 ``--timesteps``
n_envs     integer >= 1                                 ``--n-envs``
config     path of a YAML config (relative to the spec) ``--config``
set        mapping ``dotted.key: value``                ``--set key=value``
========== ============================================ ==================================

Every cell needs a ``variant`` or a ``preset`` (one of the two). Cells are named from their
axis values in axis order (``variant-full__seed-2``) and expanded in that order, the last axis
varying fastest. The spec's *digest* is the SHA-256 of its canonical JSON form plus the
content of every config file it names, so reformatting or commenting the YAML keeps it, and
changing any value, or a referenced config file, changes it.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pulslam.errors import ConfigError
from pulslam.provenance import file_digest
from pulslam.yamlio import load_yaml_file, load_yaml_text

TOP_KEYS: tuple[str, ...] = ("name", "description", "fixed", "axes")
"""Keys allowed at the top of a spec."""

SETTING_KEYS: tuple[str, ...] = (
    "variant", "preset", "seed", "world", "backend", "timesteps", "n_envs", "config", "set",
)
"""Keys allowed in ``fixed`` and ``axes`` (``set`` holds config overrides)."""

MAX_CELLS = 10_000
"""Largest grid a spec may expand to (a typo such as ``seed: range`` should not start 10⁶ runs)."""

Scalar = str | int | float | bool | None


@dataclass(frozen=True)
class CellSettings:
    """What one cell trains: the arguments of :func:`pulslam.train.train`.

    ``overrides`` are ``key=value`` strings (``--set``), ``config`` an absolute path or None.
    """

    variant: str | None = None
    preset: str | None = None
    seed: int | None = None
    world: str | None = None
    backend: str | None = None
    timesteps: int | None = None
    n_envs: int | None = None
    config: str | None = None
    overrides: tuple[str, ...] = ()

    def as_json(self) -> dict[str, Any]:
        """JSON form (``sweep.json``); ``overrides`` as a list."""
        return {
            "variant": self.variant, "preset": self.preset, "seed": self.seed,
            "world": self.world, "backend": self.backend, "timesteps": self.timesteps,
            "n_envs": self.n_envs, "config": self.config, "overrides": list(self.overrides),
        }


@dataclass(frozen=True)
class Cell:
    """One grid point: its folder name, its axis values (``{"variant": "lsd", ...}``, override
    axes as ``"set.<key>"``) and the settings it trains with."""

    name: str
    axes: dict[str, Any]
    settings: CellSettings


@dataclass(frozen=True)
class SweepSpec:
    """A validated spec: ``fixed`` settings, ``axes`` (name → non-empty list of values, in
    file order; override axes named ``set.<key>``), and where it came from."""

    source: str
    name: str
    description: str
    fixed: dict[str, Any]
    axes: dict[str, list[Any]]
    digest: str
    config_digests: dict[str, str] = field(default_factory=dict)

    def canonical(self) -> dict[str, Any]:
        """The spec as canonical JSON data (what the digest covers, with config digests)."""
        return {"name": self.name, "description": self.description, "fixed": self.fixed,
                "axes": self.axes, "config_digests": self.config_digests}

    def cells(self) -> list[Cell]:
        """Every cell of the grid, in order (see the module notes)."""
        names = list(self.axes)
        cells: list[Cell] = []
        for values in itertools.product(*(self.axes[n] for n in names)):
            axes = dict(zip(names, values, strict=True))
            cells.append(Cell(name=cell_name(axes), axes=axes,
                              settings=_settings(self.fixed, axes)))
        seen: dict[str, dict[str, Any]] = {}
        for cell in cells:
            if cell.name in seen:
                raise ConfigError(
                    f"{self.source}: cells {seen[cell.name]} and {cell.axes} get the same folder "
                    f"name {cell.name!r}; make the axis values differ in letters or digits")
            seen[cell.name] = cell.axes
        return cells

    @property
    def axis_names(self) -> list[str]:
        """Axis names in order."""
        return list(self.axes)


def _slug(value: Any) -> str:
    text = format_value(value) if not isinstance(value, str) else value
    slug = re.sub(r"[^A-Za-z0-9.+-]+", "_", text).strip("_")
    return slug or "_"


def cell_name(axes: Mapping[str, Any]) -> str:
    """Folder name of a cell: ``<axis>-<value>`` joined by ``__`` (``variant-full__seed-2``);
    characters other than letters, digits, ``.``, ``+`` and ``-`` become ``_``; an override axis
    ``set.reward.w_path`` is named by its key (``reward.w_path-0.5``)."""
    if not axes:
        return "run"
    parts = []
    for key, value in axes.items():
        label = key[len("set."):] if key.startswith("set.") else key
        parts.append(f"{_slug(label)}-{_slug(value)}")
    return "__".join(parts)


def format_value(value: Any) -> str:
    """A config value as the text of ``--set key=<text>`` (read back as YAML to ``value``)."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        text = repr(value)
        if "e" in text and "." not in text.split("e")[0]:
            mantissa, exponent = text.split("e")
            text = f"{mantissa}.0e{exponent}"  # YAML 1.1 reads 1e-05 as a string
        return {"inf": ".inf", "-inf": "-.inf", "nan": ".nan"}.get(text, text)
    if isinstance(value, list):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    return json.dumps(str(value))  # a quoted YAML string: never re-typed as a number


def _settings(fixed: Mapping[str, Any], axes: Mapping[str, Any]) -> CellSettings:
    merged: dict[str, Any] = {k: v for k, v in fixed.items() if k != "set"}
    overrides: dict[str, Any] = dict(fixed.get("set", {}))
    for key, value in axes.items():
        if key.startswith("set."):
            overrides[key[len("set."):]] = value
        else:
            merged[key] = value
    return CellSettings(
        variant=merged.get("variant"), preset=merged.get("preset"), seed=merged.get("seed"),
        world=merged.get("world"), backend=merged.get("backend"),
        timesteps=merged.get("timesteps"), n_envs=merged.get("n_envs"),
        config=merged.get("config"),
        overrides=tuple(f"{k}={format_value(v)}" for k, v in overrides.items()),
    )


# ----------------------------------------------------------------------------- validation
def _type_error(where: str, value: Any, wanted: str) -> ConfigError:
    return ConfigError(f"{where}: expected {wanted}, got {type(value).__name__} {value!r}")


def _check_int(where: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise _type_error(where, value, f"an integer >= {minimum}")
    if value < minimum:
        raise ConfigError(f"{where}: expected an integer >= {minimum}, got {value}")
    return value


def _check_str(where: str, value: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        raise _type_error(where, value, "a non-empty string")
    return value


def _check_override_value(where: str, value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return value
    if value is None or isinstance(value, str | int | float | bool):
        return value
    if isinstance(value, list) and all(
        v is None or isinstance(v, str | int | float | bool) for v in value
    ):
        return value
    raise _type_error(where, value, "a scalar or a list of scalars (a config value)")


def _check_value(source: str, where: str, key: str, value: Any, base: Path) -> Any:
    """One setting value, checked by type; ``config`` paths are made absolute."""
    if key in ("seed",):
        return _check_int(where, value, 0)
    if key in ("timesteps", "n_envs"):
        return _check_int(where, value, 1)
    if key == "variant":
        from pulslam.errors import UnknownNameError
        from pulslam.training.variants import check_variant

        name = _check_str(where, value)
        try:
            check_variant(name)
        except UnknownNameError as err:
            raise ConfigError(f"{where}: {err}") from None
        return name
    if key == "config":
        path = Path(_check_str(where, value)).expanduser()
        path = path if path.is_absolute() else base / path
        if not path.is_file():
            raise ConfigError(f"{where}: config file {str(path)!r} not found")
        return str(path.resolve())
    return _check_str(where, value)  # preset, world, backend


def _check_override_key(where: str, key: Any) -> str:
    if not isinstance(key, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z0-9_]+)+",
                                                    key):
        raise ConfigError(f"{where}: {key!r} is not a dotted config key such as lsd.alpha")
    return key


def _check_section(source: str, section: str, data: Any) -> Any:
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: {section}: expected a mapping of settings, got "
                          f"{type(data).__name__}")
    for key in data:
        if key not in SETTING_KEYS:
            raise ConfigError(f"{source}: {section}: unknown key {key!r}; known keys: "
                              f"{', '.join(SETTING_KEYS)}")
    return data


def _check_fixed(source: str, data: Any, base: Path) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in _check_section(source, "fixed", data).items():
        where = f"{source}: fixed.{key}"
        if key == "set":
            if not isinstance(value, dict):
                raise _type_error(where, value, "a mapping of dotted.key: value")
            out["set"] = {
                _check_override_key(where, k): _check_override_value(f"{where}.{k}", v)
                for k, v in value.items()
            }
        else:
            out[key] = _check_value(source, where, key, value, base)
    return out


def _check_axis(source: str, where: str, values: Any) -> list[Any]:
    if not isinstance(values, list):
        raise _type_error(where, values, "a list of values (an axis)")
    if not values:
        raise ConfigError(f"{where}: empty axis; give at least one value")
    canonical = [json.dumps(v, sort_keys=True) for v in values]
    for i, text in enumerate(canonical):
        if canonical.index(text) != i:
            raise ConfigError(f"{where}: value {values[i]!r} appears twice")
    return values


def _check_axes(source: str, data: Any, base: Path) -> dict[str, list[Any]]:
    if data is None or data == {}:
        raise ConfigError(f"{source}: axes: give at least one axis, e.g. seed: [0, 1, 2]")
    out: dict[str, list[Any]] = {}
    for key, values in _check_section(source, "axes", data).items():
        if key == "set":
            if not isinstance(values, dict) or not values:
                raise _type_error(f"{source}: axes.set", values,
                                  "a non-empty mapping of dotted.key: [values]")
            for k, vals in values.items():
                where = f"{source}: axes.set.{_check_override_key(f'{source}: axes.set', k)}"
                out[f"set.{k}"] = [_check_override_value(f"{where}[{i}]", v)
                                   for i, v in enumerate(_check_axis(source, where, vals))]
            continue
        where = f"{source}: axes.{key}"
        out[key] = [_check_value(source, f"{where}[{i}]", key, v, base)
                    for i, v in enumerate(_check_axis(source, where, values))]
    return out


def parse_spec(data: Any, source: str = "<spec>", base: str | os.PathLike[str] = ".") -> SweepSpec:
    """Validate spec ``data`` (parsed YAML) and return a :class:`SweepSpec`.

    Args:
        source: names the spec in error messages.
        base: folder relative ``config`` paths are resolved against.

    Raises:
        ConfigError: an unknown key, an empty axis, a value of the wrong type, a key both fixed
            and an axis, a cell without ``variant`` or ``preset`` (or with both), a grid larger
            than :data:`MAX_CELLS`, or two cells with the same folder name.
    """
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: top level must be a mapping with keys "
                          f"{', '.join(TOP_KEYS)}")
    for key in data:
        if key not in TOP_KEYS:
            raise ConfigError(f"{source}: unknown key {key!r}; known keys: {', '.join(TOP_KEYS)}")
    base_dir = Path(base)
    name = data.get("name", "")
    description = data.get("description", "")
    for key, value in (("name", name), ("description", description)):
        if not isinstance(value, str):
            raise _type_error(f"{source}: {key}", value, "a string")
    fixed = _check_fixed(source, data.get("fixed"), base_dir)
    axes = _check_axes(source, data.get("axes"), base_dir)
    for key in axes:
        fixed_key = key in fixed or (key.startswith("set.") and key[4:] in fixed.get("set", {}))
        if fixed_key:
            raise ConfigError(f"{source}: {key!r} is both fixed and an axis; keep it in one")
    has = {k: k in fixed or k in axes for k in ("variant", "preset")}
    if has["variant"] == has["preset"]:
        raise ConfigError(f"{source}: give each cell a variant or a preset (one of the two, in "
                          f"fixed or axes)")
    size = math.prod(len(v) for v in axes.values())
    if size > MAX_CELLS:
        raise ConfigError(f"{source}: the grid has {size} cells, more than {MAX_CELLS}")
    configs = sorted({fixed["config"]} if "config" in fixed else set(axes.get("config", [])))
    config_digests = {path: file_digest(path) for path in configs}
    canonical = {"name": name, "description": description, "fixed": fixed, "axes": axes,
                 "config_digests": config_digests}
    digest = hashlib.sha256(
        json.dumps(canonical, sort_keys=True, separators=(",", ":")).encode()
    ).hexdigest()
    spec = SweepSpec(source=source, name=name, description=description, fixed=fixed, axes=axes,
                     digest=digest, config_digests=config_digests)
    spec.cells()  # refuses folder-name collisions now
    return spec


SHIPPED_DIR = Path(__file__).resolve().parent.parent / "configs" / "sweeps"
"""Specs shipped with the package (``pulslam sweep ablation`` finds ``ablation.yaml`` here)."""


def shipped_specs() -> list[str]:
    """Names of the shipped specs."""
    return sorted(p.stem for p in SHIPPED_DIR.glob("*.yaml"))


def resolve_spec_path(path: str | os.PathLike[str]) -> Path:
    """``path`` if it is a file, else the shipped spec of that name; :class:`ConfigError`
    listing the shipped ones if neither exists."""
    p = Path(path)
    if p.is_file():
        return p
    shipped = SHIPPED_DIR / f"{p.name}.yaml"
    if p.parent == Path(".") and p.suffix == "" and shipped.is_file():
        return shipped
    raise ConfigError(f"{p}: spec file not found (shipped specs: {', '.join(shipped_specs())})")


def apply_fixed(data: Any, items: list[str] | tuple[str, ...], source: str) -> Any:
    """Set ``key=value`` items (``value`` read as YAML) in a spec's ``fixed`` section: a
    setting (``timesteps=4096``) or an override (``set.train.eval_every=2048``). A setting that
    is an axis replaces the axis (``seed=0`` runs one seed)."""
    if not items:
        return data
    if not isinstance(data, dict):
        return data  # parse_spec reports it
    data = json.loads(json.dumps(data))  # a copy (spec data is JSON-like)
    fixed = data.get("fixed") or {}
    axes = data.get("axes") or {}
    if not isinstance(fixed, dict) or not isinstance(axes, dict):
        return data
    for item in items:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError(f"fixed {item!r}: expected key=value (e.g. timesteps=4096)")
        value = load_yaml_text(raw, source=f"fixed {key!r}") if raw.strip() else ""
        if key.startswith("set."):
            override = key[len("set."):]
            overrides = fixed.setdefault("set", {})
            if not isinstance(overrides, dict):
                raise ConfigError(f"{source}: fixed.set: expected a mapping")
            overrides[override] = value
            if isinstance(axes.get("set"), dict):
                axes["set"].pop(override, None)
                if not axes["set"]:
                    axes.pop("set")
        else:
            fixed[key] = value
            axes.pop(key, None)
    data["fixed"], data["axes"] = fixed, axes
    return data


def load_spec(path: str | os.PathLike[str], fixed: list[str] | tuple[str, ...] = ()
              ) -> SweepSpec:
    """Read and validate a spec file, or a shipped spec by name (see :func:`parse_spec`),
    with ``fixed`` items applied (:func:`apply_fixed`); errors name the file."""
    p = resolve_spec_path(path)
    data = apply_fixed(load_yaml_file(p), tuple(fixed), str(p))
    return parse_spec(data, source=str(p), base=p.resolve().parent)

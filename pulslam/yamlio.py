"""Strict, safe YAML loading with limits against hostile files: every YAML pulslam reads.

``yaml.safe_load`` never runs code, but anchors and aliases can still expand a tiny file
into a structure with billions of nodes once it is walked ("billion laughs"). This loader
refuses files over a size limit, documents with more aliases than a limit and documents whose
aliases expand to more nodes than a limit. It is also strict where plain PyYAML is lenient:

* a mapping that repeats a key is refused (PyYAML keeps the last value silently);
* dates and timestamps are not special: ``2001-02-30`` stays the string it is (an invalid
  date would otherwise escape as ``ValueError``), and a field that wants a number says so;
* an integer of more than :data:`MAX_YAML_INT_DIGITS` digits is refused (Python's own limit
  would otherwise escape as ``ValueError``).

:func:`check_value_types` completes it after validation: a YAML ``true`` / ``false`` given
where a number is expected, or a non-finite number (``.inf``, ``.nan``), is refused naming
its dotted key.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, ClassVar

import yaml

from pulslam.errors import ConfigError

MAX_YAML_BYTES = 4 * 1024 * 1024
"""Largest YAML file accepted (4 MiB): configs and world files are far smaller."""

MAX_YAML_ALIASES = 256
"""Most alias references accepted in one document (a config needs a handful at most)."""

MAX_YAML_NODES = 1_000_000
"""Most nodes a document may hold once its aliases are expanded. A few aliases nested in each
other expand exponentially (30 levels of ``[*a, *a]`` is 2³⁰ nodes), and validating or
printing such a value would never finish; a 4 MiB file without aliases holds fewer nodes."""

MAX_YAML_INT_DIGITS = 100
"""Most digits of a YAML integer (no pulslam value needs more than a few dozen)."""


def _where(node: Any) -> str:
    mark = getattr(node, "start_mark", None)
    return f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""


class _LimitedSafeLoader(yaml.SafeLoader):
    """A SafeLoader that counts alias nodes, refuses repeated keys and oversized integers,
    and reads dates as plain strings."""

    # A copy of the resolver table without the timestamp rule (shared with SafeLoader
    # otherwise): a date-like scalar resolves to ``str``.
    yaml_implicit_resolvers: ClassVar[dict[Any, Any]] = {
        first: [(tag, rx) for tag, rx in rules if tag != "tag:yaml.org,2002:timestamp"]
        for first, rules in yaml.SafeLoader.yaml_implicit_resolvers.items()
    }

    def __init__(self, stream: Any) -> None:
        super().__init__(stream)
        self._aliases = 0

    def construct_mapping(self, node: Any, deep: bool = False) -> dict[Any, Any]:
        if isinstance(node, yaml.MappingNode):
            # Explicit keys only: a key given beside a merge (``<<: *base``) overrides the
            # merged one, as YAML specifies.
            seen: set[Any] = set()
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    duplicate = key in seen
                    seen.add(key)
                except TypeError:  # an unhashable key: PyYAML refuses it below
                    continue
                if duplicate:
                    raise ConfigError(f"{_where(key_node)}key {key!r} appears twice in one "
                                      "mapping (give each key once)")
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_int(self, node: Any) -> int:
        text = str(node.value)
        digits = sum(ch.isdigit() for ch in text)
        if digits > MAX_YAML_INT_DIGITS:
            raise ConfigError(f"{_where(node)}integer of {digits} digits exceeds the limit of "
                              f"{MAX_YAML_INT_DIGITS}")
        try:
            return int(super().construct_yaml_int(node))
        except ValueError as err:
            raise ConfigError(f"{_where(node)}invalid integer {text[:40]!r} ({err})") from None

    def construct_yaml_float(self, node: Any) -> float:
        try:
            return float(super().construct_yaml_float(node))
        except (ValueError, OverflowError) as err:
            raise ConfigError(f"{_where(node)}invalid number {str(node.value)[:40]!r} "
                              f"({err})") from None

    def compose_node(self, parent: Any, index: Any) -> Any:  # type: ignore[override]
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_YAML_ALIASES:
                raise ConfigError(
                    f"YAML uses more than {MAX_YAML_ALIASES} aliases (anchor expansion refused)"
                )
        return super().compose_node(parent, index)


_LimitedSafeLoader.add_constructor("tag:yaml.org,2002:int", _LimitedSafeLoader.construct_yaml_int)
_LimitedSafeLoader.add_constructor("tag:yaml.org,2002:float",
                                   _LimitedSafeLoader.construct_yaml_float)
# An explicit ``!!timestamp`` tag reads as the string it is, like an untagged date.
_LimitedSafeLoader.add_constructor("tag:yaml.org,2002:timestamp",
                                   yaml.SafeLoader.construct_yaml_str)


def _expanded_nodes(data: Any) -> int:
    """Nodes of ``data`` with shared (aliased) parts counted once per reference; a recursive
    alias or more than :data:`MAX_YAML_NODES` raises :class:`ConfigError`. Linear time: the size
    of each shared container is computed once."""
    sizes: dict[int, int] = {}
    active: set[int] = set()

    def size(node: Any) -> int:
        if not isinstance(node, dict | list):
            return 1
        key = id(node)
        if key in sizes:
            return sizes[key]
        if key in active:
            raise ConfigError("YAML has a recursive alias (an anchor used inside itself)")
        active.add(key)
        children = list(node.keys()) + list(node.values()) if isinstance(node, dict) else node
        total = 1
        for child in children:
            total += size(child)
            if total > MAX_YAML_NODES:
                raise ConfigError(f"YAML aliases expand to more than {MAX_YAML_NODES} nodes "
                                  "(anchor expansion refused)")
        active.discard(key)
        sizes[key] = total
        return total

    return size(data)


def load_yaml_text(text: str, source: str = "<string>") -> Any:
    """Parse YAML text safely; errors name ``source``."""
    try:
        data = yaml.load(text, Loader=_LimitedSafeLoader)  # a SafeLoader subclass
        _expanded_nodes(data)
        return data
    except ConfigError as err:
        raise ConfigError(f"{source}: {err}") from None
    except RecursionError:
        raise ConfigError(f"{source}: YAML nested too deeply") from None
    except (ValueError, TypeError, OverflowError) as err:  # a constructor PyYAML lets escape
        raise ConfigError(f"{source}: YAML value cannot be read: {err}") from None
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(err, "problem", None) or str(err).splitlines()[0]
        raise ConfigError(f"{source}:{where}: malformed YAML: {problem}") from None


def load_yaml_file(path: str | os.PathLike[str], error: type[Exception] = ConfigError) -> Any:
    """Read and parse a YAML file safely.

    Raises ``error`` (default :class:`ConfigError`) naming the file when it is missing,
    too large, not UTF-8 or not valid YAML.
    """
    p = Path(path)
    if not p.is_file():
        raise error(f"{p}: file not found")
    size = p.stat().st_size
    if size > MAX_YAML_BYTES:
        raise error(f"{p}: YAML file of {size} bytes exceeds the limit of {MAX_YAML_BYTES}")
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise error(f"{p}: not a UTF-8 text file") from None
    try:
        return load_yaml_text(text, source=str(p))
    except ConfigError as err:
        if error is ConfigError:
            raise
        raise error(str(err)) from None


def check_value_types(raw: Any, validated: Any, source: str, prefix: str = "") -> None:
    """Refuse what a lenient validator accepted from ``raw`` (parsed YAML) into ``validated``.

    ``validated`` is the same data after validation (``model.model_dump()``): a YAML boolean
    that became a number (``resolution: true`` read as 1.0) and any non-finite float (``.inf``,
    ``.nan``, or ``1e999`` which YAML reads as infinity) raise :class:`ConfigError` naming the
    dotted key. Keys absent from ``validated`` are skipped (the validator reports them).
    """
    if isinstance(raw, dict) and isinstance(validated, dict):
        for key, value in raw.items():
            if key in validated:
                check_value_types(value, validated[key], source, f"{prefix}{key}.")
        return
    if isinstance(raw, list | tuple) and isinstance(validated, list | tuple):
        for index, (a, b) in enumerate(zip(raw, validated, strict=False)):
            check_value_types(a, b, source, f"{prefix}{index}.")
        return
    where = prefix.rstrip(".") or "value"
    if isinstance(raw, bool) and not isinstance(validated, bool) and isinstance(
        validated, int | float
    ):
        raise ConfigError(f"{source}: {where}: expected a number, got the boolean "
                          f"{str(raw).lower()}")
    if isinstance(validated, float) and not math.isfinite(validated):
        raise ConfigError(f"{source}: {where}: must be a finite number, got {validated}")

"""Safe YAML loading with limits against hostile files.

``yaml.safe_load`` never runs code, but anchors and aliases can still expand a tiny file
into a structure with billions of nodes once it is walked ("billion laughs"). This loader
refuses files over a size limit, documents with more aliases than a limit and documents whose
aliases expand to more nodes than a limit.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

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


class _LimitedSafeLoader(yaml.SafeLoader):
    """A SafeLoader that counts alias nodes and refuses documents with too many."""

    def __init__(self, stream: Any) -> None:
        super().__init__(stream)
        self._aliases = 0

    def compose_node(self, parent: Any, index: Any) -> Any:  # type: ignore[override]
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_YAML_ALIASES:
                raise ConfigError(
                    f"YAML uses more than {MAX_YAML_ALIASES} aliases (anchor expansion refused)"
                )
        return super().compose_node(parent, index)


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

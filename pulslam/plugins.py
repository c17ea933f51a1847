"""Plugins: SLAM backends, explorers and worlds that other packages provide by name.

A distribution declares entry points in one of three groups (``pyproject.toml``)::

    [project.entry-points."pulslam.backends"]
    my-slam = "my_package.slam:MyBackend"        # factory(config=None, **kwargs) -> SlamBackend

    [project.entry-points."pulslam.explorers"]
    my-explorer = "my_package.explore:make"      # factory(config=None, seed=None, **kwargs)

    [project.entry-points."pulslam.worlds"]
    my-world = "my_package.worlds:load"          # loader(name, robot_radius=...) -> World

The registries (:func:`pulslam.slam.base.make_backend`,
:func:`pulslam.explore.base.make_explorer`, :func:`pulslam.sims.load_world`) look a name up in
the built-in registry first, then here. Because the lookup reads the installed distributions'
metadata, a name works in every process that can import the distribution (``SubprocVecEnv``
workers, ``evaluate --jobs``, Ray workers), with no registration code to run first.

The object an entry point names is the factory itself. If importing it already registered the
name with ``@register_backend`` / ``@register_explorer``, that registration is used as it is.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib.metadata import EntryPoint, entry_points
from typing import Any

from pulslam.errors import PluginError

GROUPS = {
    "backends": "pulslam.backends",
    "explorers": "pulslam.explorers",
    "worlds": "pulslam.worlds",
}
"""Kind of plugin → entry-point group."""

_KIND_WORDS = {"backends": "SLAM backend", "explorers": "explorer", "worlds": "world"}


@dataclass(frozen=True)
class PluginInfo:
    """One entry point found in an installed distribution.

    Attributes:
        kind: ``backends``, ``explorers`` or ``worlds``.
        name: the name it registers.
        target: ``module:attribute`` it points at.
        distribution: ``name version`` of the distribution declaring it (``?`` if unknown).
    """

    kind: str
    name: str
    target: str
    distribution: str


def _group(kind: str) -> str:
    if kind not in GROUPS:
        raise PluginError(f"unknown plugin kind {kind!r}; kinds: {', '.join(GROUPS)}")
    return GROUPS[kind]


def _entry_points(kind: str) -> dict[str, EntryPoint]:
    # Read fresh on every call: metadata of distributions added to sys.path later is seen.
    found: dict[str, EntryPoint] = {}
    for ep in entry_points(group=_group(kind)):
        found.setdefault(ep.name, ep)
    return found


def _distribution(ep: EntryPoint) -> str:
    dist = getattr(ep, "dist", None)
    if dist is None:
        return "?"
    return f"{dist.metadata['Name']} {dist.version}"


def plugin_names(kind: str) -> list[str]:
    """Names declared in ``kind``'s entry-point group by the installed distributions, sorted."""
    return sorted(_entry_points(kind))


def list_plugins(kind: str | None = None) -> list[PluginInfo]:
    """Every installed plugin (of ``kind``, or of all kinds), without importing any."""
    kinds = [kind] if kind is not None else list(GROUPS)
    rows = []
    for k in kinds:
        for name, ep in sorted(_entry_points(k).items()):
            rows.append(PluginInfo(k, name, ep.value, _distribution(ep)))
    return rows


def load_plugin(kind: str, name: str) -> Any | None:
    """The object the entry point ``name`` of ``kind`` names, or ``None`` if none declares it.

    Raises:
        PluginError: the entry point exists but cannot be imported (the message names the
            distribution, the target and the import error).
    """
    ep = _entry_points(kind).get(name)
    if ep is None:
        return None
    try:
        return ep.load()
    except Exception as err:  # an ImportError, or anything the plugin's import raised
        raise PluginError(
            f"{_KIND_WORDS[kind]} plugin {name!r} ({ep.value}, from {_distribution(ep)}) "
            f"failed to load: {type(err).__name__}: {err}"
        ) from err


def known_names_message(kind: str, builtin: list[str]) -> str:
    """``"built in: a, b; installed plugins: c (dist 1.0)"``, for unknown-name errors."""
    plugins = [f"{p.name} ({p.distribution})" for p in list_plugins(kind)
               if p.name not in builtin]
    text = f"built in: {', '.join(sorted(builtin)) or '(none)'}"
    if plugins:
        return f"{text}; installed plugins: {', '.join(plugins)}"
    return f"{text}; no plugins installed (entry-point group {GROUPS[kind]!r})"


def load_plugin_world(text: str, robot_radius: float) -> Any | None:
    """The world a ``pulslam.worlds`` plugin gives for ``text``, or ``None`` if none declares it.

    The entry point is chosen by the whole text (``my-world``) or by the part before the first
    ``:`` (``my-family:3``, so one loader can serve many worlds); the loader is called as
    ``loader(text, robot_radius=robot_radius)`` and must return a
    :class:`pulslam.sims.world.World`.

    Raises:
        PluginError: the plugin cannot be imported, or its loader does not return a World.
    """
    from pulslam.sims.world import World

    names = _entry_points("worlds")
    name = text if text in names else text.split(":", 1)[0]
    if name not in names:
        return None
    loader = load_plugin("worlds", name)
    world = loader(text, robot_radius=robot_radius)  # type: ignore[misc]
    if not isinstance(world, World):
        raise PluginError(f"world plugin {name!r} returned {type(world).__name__} for "
                          f"{text!r}, not a pulslam.sims.world.World")
    return world


def registering(registry: dict[str, Any], name: str, what: str) -> Any:
    """A decorator that adds its factory to ``registry`` as ``name``; refuses duplicates.

    ``what`` names the kind in the error (``"SLAM backend"``, ``"explorer"``).
    """
    from pulslam.errors import DuplicateNameError

    def decorator(factory: Any) -> Any:
        if name in registry:
            raise DuplicateNameError(f"{what} {name!r} is already registered "
                                     f"(by {registry[name]!r})")
        registry[name] = factory
        return factory

    return decorator


def plugin_factory(registry: dict[str, Any], kind: str, name: str, signature: str) -> Any | None:
    """The factory the ``kind`` plugin ``name`` provides, kept in ``registry``; ``None`` if no
    plugin declares it.

    If importing the entry point's target registered ``name`` itself (a decorator), that
    registration is used. ``signature`` is the call the group requires, for the error.

    Raises:
        PluginError: the plugin cannot be imported or does not name a callable.
    """
    loaded = load_plugin(kind, name)
    if loaded is None:
        return None
    factory = registry.get(name, loaded)
    if not callable(factory):
        raise PluginError(f"{_KIND_WORDS[kind]} plugin {name!r} names {loaded!r}, which is not "
                          f"a callable {signature}")
    registry.setdefault(name, factory)
    return factory

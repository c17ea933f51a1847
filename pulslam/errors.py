"""The project's exception types.

Every error raised for bad user input is a :class:`PulslamError` subclass whose message
names the offending file, field or value and says what would be valid. The CLI turns these
into one line on stderr and exit status 2.
"""

from __future__ import annotations


class PulslamError(Exception):
    """Base class of every error this library raises on purpose."""


class ConfigError(PulslamError, ValueError):
    """A configuration value, override or config file is invalid."""


class WorldError(PulslamError, ValueError):
    """A world file, map image or world parameter is invalid."""


class DataFormatError(PulslamError, ValueError):
    """A data file (CARMEN log, g2o graph, ROS bag, TUM trajectory) is malformed."""


class UnknownNameError(PulslamError, KeyError):
    """A name (backend, method, world, variant, …) is not registered.

    ``str()`` gives the plain message (``KeyError`` would quote it).
    """

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class DuplicateNameError(PulslamError, ValueError):
    """A registry already holds the name being registered."""


class InvalidArgumentError(PulslamError, ValueError):
    """A function or environment argument is outside its valid range."""


class SlamError(PulslamError, RuntimeError):
    """The SLAM stack cannot continue (e.g. an optimiser failure it cannot recover from)."""


class CheckpointError(PulslamError, RuntimeError):
    """A checkpoint or run folder cannot be used (missing, incompatible, would be overwritten)."""


class ResultsError(PulslamError, RuntimeError):
    """A results folder holds results of a different run or cannot be written."""


class PluginError(PulslamError, RuntimeError):
    """An installed plugin (an entry point of ``pulslam.backends`` / ``explorers`` / ``worlds``)
    cannot be loaded or does not return what its group requires."""

"""Building blocks of the config sections: a strict section base and sourced fields.

Every config field says where its default comes from (the paper's Table 1, an equation, a
datasheet, a ROS package, a library default or a project choice); ``pulslam config show``
prints it (:mod:`pulslam.provenance`). :func:`sourced` declares a field with its default,
that source, a description and its bounds in one call, so a section reads as a table.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field

PAPER_TABLE_1 = "paper Table 1"
PROJECT_CHOICE = "project choice"
SB3_DEFAULT = "stable-baselines3 default"


class Section(BaseModel):
    """Base of every config section: an unknown key is an error, never silently dropped."""

    model_config = ConfigDict(extra="forbid")


def sourced(default: Any, source: str, description: str | None = None, **bounds: Any) -> Any:
    """A pydantic field whose default comes from ``source``.

    Args:
        default: the field's default value.
        source: where the default comes from (``"paper Table 1"``, ``"paper eq. 2"``,
            ``"LDS-01 lidar datasheet"``, ``"project choice"``, …).
        description: what the field means, with its unit.
        bounds: pydantic constraints (``gt``, ``ge``, ``lt``, ``le``, ``min_length``…).
    """
    return Field(default, description=description, json_schema_extra={"source": source},
                 **bounds)


def project_choice(default: Any, description: str | None = None, **bounds: Any) -> Any:
    """A field whose default is the project's own choice (the paper and datasheets are silent)."""
    return sourced(default, PROJECT_CHOICE, description, **bounds)

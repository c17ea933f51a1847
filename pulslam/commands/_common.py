"""Helpers shared by the CLI command modules."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from pulslam import folders
from pulslam.errors import InvalidArgumentError
from pulslam.types import Pose


def parse_floats(text: str, count: int, option: str) -> list[float]:
    """Parse ``"a,b,c"`` into ``count`` finite floats; errors name ``option``."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != count:
        raise InvalidArgumentError(
            f"{option} {text!r}: expected {count} comma-separated numbers, got {len(parts)}"
        )
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise InvalidArgumentError(f"{option} {text!r}: not a list of numbers") from None
    if not all(np.isfinite(values)):
        raise InvalidArgumentError(f"{option} {text!r}: values must be finite")
    return values


def parse_start(text: str | None) -> Pose | None:
    """Parse ``--start x,y,theta`` (metres, metres, radians) or ``None``."""
    if text is None:
        return None
    return np.array(parse_floats(text, 3, "--start"), dtype=np.float64)


def prepare_out_dir(out: Path, marker: str, force: bool) -> Path:
    """:func:`pulslam.folders.prepare_out_dir` with errors naming ``--out`` and ``--force``."""
    return folders.prepare_out_dir(out, marker, force, what="--out")


@contextmanager
def output_folder(out: Path, marker: str, force: bool) -> Iterator[Path]:
    """:func:`prepare_out_dir`, and remove the folder again if the command fails before
    writing anything into it (a refused input leaves no empty folder behind)."""
    existed = out.exists()
    folder = prepare_out_dir(out, marker, force)
    try:
        yield folder
    except BaseException:
        if not existed and folder.is_dir() and not any(folder.iterdir()):
            folder.rmdir()
        raise

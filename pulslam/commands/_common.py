"""Helpers shared by the CLI command modules."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from pulslam.errors import InvalidArgumentError, ResultsError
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


_KINDS = {"metrics.json": "explore", "run.json": "train", "summary.json": "slam"}


def check_out_folder(out: Path, kind: str, force: bool, legacy: tuple[str, ...] = ()) -> bool:
    """:func:`pulslam.outputs.check_output_folder` with its refusal worded for ``--out`` /
    ``--force``."""
    from pulslam.outputs import FORCE_HINT, check_output_folder

    try:
        return check_output_folder(out, kind, force, legacy)
    except ResultsError as err:
        raise ResultsError(f"--out {err}".replace(FORCE_HINT, "or pass --force")) from None


def prepare_out_dir(out: Path, marker: str, force: bool) -> Path:
    """:func:`pulslam.folders.prepare_out_dir` with errors naming ``--out`` and ``--force``."""
    from pulslam import folders

    return folders.prepare_out_dir(out, marker, force, what="--out")


@contextmanager
def output_folder(out: Path, marker: str, force: bool, kind: str | None = None
                  ) -> Iterator[Path]:
    """:func:`prepare_out_dir` under the folder's lock; a folder this call created is removed
    again if the command fails before writing anything into it (a refused input leaves no
    empty folder behind)."""
    from pulslam.outputs import results_folder

    kind = kind or _KINDS.get(marker, Path(marker).stem)
    if check_out_folder(out, kind, force, (marker,)) and not force:
        raise ResultsError(
            f"--out {out}: already holds results ({marker}); pass --force to overwrite"
        )
    with results_folder(out, kind, force, (marker,)) as folder:
        yield folder

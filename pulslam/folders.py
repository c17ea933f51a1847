"""Output folders: create one, and refuse to overwrite results already in it."""

from __future__ import annotations

from pathlib import Path

from pulslam.errors import ResultsError


def prepare_out_dir(out: Path, marker: str, force: bool, what: str = "out") -> Path:
    """Create folder ``out``; refuse one that already holds ``marker`` unless ``force``.

    Args:
        out: the folder.
        marker: a file whose presence means the folder holds earlier results.
        force: overwrite such a folder.
        what: how errors name the folder (the parameter, or a CLI flag such as ``--out``).

    Raises:
        ResultsError: ``out`` is a file, or holds ``marker`` and ``force`` is false.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ResultsError(f"{what} {out}: exists and is not a folder")
    if (out / marker).exists() and not force:
        raise ResultsError(
            f"{what} {out}: already holds results ({marker}); pass "
            f"{'--force' if what.startswith('--') else 'force=True'} to overwrite"
        )
    out.mkdir(parents=True, exist_ok=True)
    return out

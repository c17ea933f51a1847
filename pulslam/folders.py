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
        ResultsError: ``out`` is a file, holds ``marker`` and ``force`` is false, or is a
            non-empty folder without pulslam results and ``force`` is false
            (:mod:`pulslam.outputs`).
    """
    from pulslam.outputs import FORCE_HINT, check_output_folder, claim_output_folder

    out = Path(out)
    kind = {"metrics.json": "explore", "run.json": "train", "summary.json": "slam"}.get(
        marker, Path(marker).stem)
    flag = "--force" if what.startswith("--") else "force=True"
    try:  # the guard of pulslam.outputs: also refuses a folder of other files
        holds = check_output_folder(out, kind, force, (marker,))
    except ResultsError as err:
        raise ResultsError(f"{what} {err}".replace(FORCE_HINT, f"or pass {flag}")) from None
    if holds and not force:
        raise ResultsError(f"{what} {out}: already holds results ({marker}); pass {flag} to "
                           "overwrite")
    return claim_output_folder(out, kind)

"""The per-episode training CSV (``episodes.csv``): one row per finished episode.

Columns (in order):

==================== =====================================================================
``variant``          ``baseline`` / ``lsd`` / ``full``
``seed``             the run's seed
``episode``          1, 2, … in the order episodes finished (over all parallel envs)
``env``              index of the parallel env that ran it
``timestep``         the run's total env steps when it finished (``model.num_timesteps``)
``steps``            env steps of the episode
``sim_time``         simulated seconds of the episode
``path_length``      metres driven
``coverage``         map coverage ratio at the end, [0, 1]
``reward``           undiscounted episode return
``termination_reason`` ``collision``, ``lidar_static``, ``map_stagnation``, ``time_limit``, …
==================== =====================================================================

Rows are appended and flushed as episodes finish. On ``--resume`` the file is rewritten
(atomically) without the rows of episodes that finished after the checkpoint's timestep, since
training restarts from there; a torn last line from a hard kill is dropped the same way.
"""

from __future__ import annotations

import csv
import io
import os
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from pulslam.atomic import write_text
from pulslam.errors import DataFormatError

COLUMNS: tuple[str, ...] = (
    "variant",
    "seed",
    "episode",
    "env",
    "timestep",
    "steps",
    "sim_time",
    "path_length",
    "coverage",
    "reward",
    "termination_reason",
)


@dataclass(frozen=True)
class EpisodeRow:
    """One finished training episode (see the module's column table)."""

    variant: str
    seed: int
    episode: int
    env: int
    timestep: int
    steps: int
    sim_time: float
    path_length: float
    coverage: float
    reward: float
    termination_reason: str

    def as_strings(self) -> list[str]:
        """The row as CSV fields (floats with enough digits to round-trip)."""
        out: list[str] = []
        for name in COLUMNS:
            value = getattr(self, name)
            out.append(repr(float(value)) if isinstance(value, float) else str(value))
        return out


def _parse(record: dict[str, str]) -> EpisodeRow:
    return EpisodeRow(
        variant=record["variant"],
        seed=int(record["seed"]),
        episode=int(record["episode"]),
        env=int(record["env"]),
        timestep=int(record["timestep"]),
        steps=int(record["steps"]),
        sim_time=float(record["sim_time"]),
        path_length=float(record["path_length"]),
        coverage=float(record["coverage"]),
        reward=float(record["reward"]),
        termination_reason=record["termination_reason"],
    )


def read_episodes(path: str | os.PathLike[str], strict: bool = True) -> list[EpisodeRow]:
    """Read ``episodes.csv``.

    Args:
        strict: raise :class:`DataFormatError` on a malformed row; with ``False`` malformed
            rows (a torn last line) are skipped.
    """
    p = Path(path)
    if not p.is_file():
        raise DataFormatError(f"{p}: episode CSV not found")
    rows: list[EpisodeRow] = []
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise DataFormatError(f"{p}: not a UTF-8 text file (expected an episode CSV)") from None
    with io.StringIO(text, newline="") as handle:
        reader = csv.DictReader(handle)
        if reader.fieldnames is None or tuple(reader.fieldnames) != COLUMNS:
            raise DataFormatError(f"{p}: header must be {','.join(COLUMNS)}")
        for line, record in enumerate(reader, start=2):
            try:
                if None in record or any(v is None for v in record.values()):
                    raise ValueError("wrong number of fields")
                rows.append(_parse(record))
            except (ValueError, KeyError) as err:
                if strict:
                    raise DataFormatError(f"{p}: line {line}: {err}") from None
    return rows


class EpisodeWriter:
    """Append rows to ``episodes.csv``, flushing each one.

    ``start(resume_timestep)`` opens the file: a fresh file with a header, or (resume) the
    existing rows up to ``resume_timestep`` rewritten atomically, then opened for appending.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.episodes = 0
        self._handle: IO[str] | None = None
        self._writer: Any = None

    def start(self, resume_timestep: int | None = None) -> None:
        """Open for appending (see the class notes)."""
        kept: list[EpisodeRow] = []
        if resume_timestep is not None and self.path.exists():
            kept = [r for r in read_episodes(self.path, strict=False)
                    if r.timestep <= resume_timestep]
        lines = [",".join(COLUMNS)] + [",".join(_quote(f) for f in r.as_strings()) for r in kept]
        write_text(self.path, "\n".join(lines) + "\n")
        self.episodes = max((r.episode for r in kept), default=0)
        self._handle = self.path.open("a", newline="", encoding="utf-8")
        self._writer = csv.writer(self._handle, lineterminator="\n")

    def write(self, row: EpisodeRow) -> None:
        """Append one row and flush it to the OS."""
        if self._handle is None:
            raise RuntimeError("EpisodeWriter.start() was not called")
        self._writer.writerow(row.as_strings())
        self._handle.flush()
        self.episodes = max(self.episodes, row.episode)

    def close(self) -> None:
        """Close the file (idempotent)."""
        if self._handle is not None:
            self._handle.close()
            self._handle = None


def _quote(field: str) -> str:
    if any(c in field for c in ',"\n'):
        return '"' + field.replace('"', '""') + '"'
    return field

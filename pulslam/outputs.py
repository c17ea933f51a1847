"""Output folders and files: nothing the user wrote is overwritten, one writer at a time.

Every command that writes into a folder (``explore``, ``evaluate``, ``train``, ``slam``) goes
through :func:`check_output_folder` before it runs and :func:`claim_output_folder` when it
starts writing:

* a path that exists and is not a folder is refused;
* a folder that is not empty must be a pulslam results folder: it holds the results marker
  (:data:`RESULTS_MARKER`, naming the kind of results) or, for folders written before the
  marker existed, the kind's own marker file (``metrics.json``, ``run.json`` …). Anything
  else — a folder of the user's own files — is refused unless ``force`` is given;
* results of another kind (a training run given to ``evaluate``) are refused even with
  ``force``;
* :class:`FolderLock` makes a second process writing into the same folder fail at once,
  naming the process (pid, host, start time) that holds it. A lock left by a killed process
  on this host is taken over.

Files (``show --out``, figures) go through :func:`check_output_file`: an existing file is
replaced only with ``force``, never when it is one of the command's inputs, and the suffix
must be one the writer supports (the bytes written always match the name).
"""

from __future__ import annotations

import json
import os
import socket
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from pulslam.atomic import write_json
from pulslam.errors import ResultsError

RESULTS_MARKER = ".pulslam-results.json"
"""Marker file of a results folder: ``{"kind": "evaluate" | "explore" | "train" | …}``."""

LOCK_FILE = ".pulslam.lock"
"""Lock file of a folder being written: the holder's pid, host and start time (JSON)."""

_OWN_FILES = (RESULTS_MARKER, LOCK_FILE)

FORCE_HINT = "or force writing into it"
"""The end of the refusal of a folder of other files (the CLI words it as its flag)."""


def _marker_kind(out: Path) -> str | None:
    """The kind recorded in ``out``'s results marker, or ``None`` without a marker."""
    path = out / RESULTS_MARKER
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError):
        raise ResultsError(f"{path}: results marker is not valid JSON; use another folder"
                           ) from None
    kind = data.get("kind") if isinstance(data, dict) else None
    if not isinstance(kind, str):
        raise ResultsError(f"{path}: results marker lacks its 'kind'; use another folder")
    return kind


def check_output_folder(
    out: str | os.PathLike[str], kind: str, force: bool, legacy_markers: Iterable[str] = ()
) -> bool:
    """Check that ``out`` may receive results of ``kind``, without creating or writing anything.

    Args:
        out: the results folder (may not exist yet).
        kind: what will be written (``"explore"``, ``"evaluate"``, ``"train"``, ``"slam"``).
        force: allow writing into a non-empty folder that holds no pulslam results.
        legacy_markers: files that mark a results folder of ``kind`` written before
            :data:`RESULTS_MARKER` existed.

    Returns:
        ``True`` when ``out`` already holds results of ``kind`` (the caller decides whether
        that means resume, refuse or overwrite), ``False`` for a new or empty folder.

    Raises:
        ResultsError: ``out`` is a file, holds results of another kind, or is a non-empty
            folder without a results marker and ``force`` is not given.
    """
    folder = Path(out)
    if folder.exists() and not folder.is_dir():
        raise ResultsError(f"{folder}: exists and is not a folder")
    if not folder.is_dir():
        return False
    found = _marker_kind(folder)
    if found is not None:
        if found != kind:
            raise ResultsError(f"{folder}: holds {found} results, not {kind} results; "
                               "use another folder")
        return True
    if any((folder / name).exists() for name in legacy_markers):
        return True
    entries = sorted(p.name for p in folder.iterdir() if p.name not in _OWN_FILES)
    if entries and not force:
        shown = ", ".join(entries[:3]) + (", …" if len(entries) > 3 else "")
        raise ResultsError(
            f"{folder}: is not empty ({shown}) and holds no pulslam results; choose a new or "
            f"empty folder, {FORCE_HINT}"
        )
    return False


def claim_output_folder(out: str | os.PathLike[str], kind: str) -> Path:
    """Create ``out`` (and parents) and write its results marker; return the folder."""
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    if not (folder / RESULTS_MARKER).is_file():
        write_json(folder / RESULTS_MARKER, {"kind": kind, "created": _now()})
    return folder


class FolderLock:
    """An exclusive lock on a results folder, held by one process (a context manager).

    The lock file is created with ``O_EXCL``, so two processes cannot both take it; it holds
    ``{"pid", "host", "started"}`` so the refusal names the holder. A lock whose process no
    longer runs on this host is stale and taken over; on another host it is respected. A
    lock recorded by this very process (left by a call that failed) is taken over too.
    """

    def __init__(self, folder: str | os.PathLike[str]) -> None:
        self.path = Path(folder) / LOCK_FILE
        self._held = False

    def acquire(self) -> None:
        """Take the lock or raise :class:`ResultsError` naming the process that holds it."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        mine = json.dumps({"pid": os.getpid(), "host": socket.gethostname(), "started": _now()})
        for _ in range(3):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                holder = self._holder()
                if holder is not None and not self._stale(holder):
                    raise ResultsError(
                        f"{self.path.parent}: in use by process {holder.get('pid')} on host "
                        f"{holder.get('host')} since {holder.get('started')}; wait for it to "
                        f"finish (or delete {self.path.name} if that process is gone)"
                    ) from None
                self.path.unlink(missing_ok=True)  # stale or unreadable: take it over
                continue
            with os.fdopen(fd, "w") as handle:
                handle.write(mine)
            self._held = True
            return
        raise ResultsError(f"{self.path}: cannot take the folder's lock")

    def release(self) -> None:
        """Remove the lock file if this process holds it."""
        if self._held:
            self.path.unlink(missing_ok=True)
            self._held = False

    def _holder(self) -> dict[str, Any] | None:
        try:
            data = json.loads(self.path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError):
            return None
        return data if isinstance(data, dict) else None

    @staticmethod
    def _stale(holder: dict[str, Any]) -> bool:
        pid = holder.get("pid")
        if holder.get("host") != socket.gethostname():
            return False
        if not isinstance(pid, int) or pid <= 0:
            return True
        if pid == os.getpid():  # left by a failed call in this process: re-enter it
            return True
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        except PermissionError:  # it runs, under another user
            return False
        return False

    def __enter__(self) -> FolderLock:
        self.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


@contextmanager
def results_folder(
    out: str | os.PathLike[str], kind: str, force: bool, legacy_markers: Iterable[str] = ()
) -> Iterator[Path]:
    """Check, lock and claim ``out`` for the duration of the block.

    A folder this call created is removed again when the block fails before anything but the
    marker and the lock was written in it (a refused run leaves no empty folder behind).
    """
    folder = Path(out)
    existed = folder.exists()
    check_output_folder(folder, kind, force, legacy_markers)
    folder.mkdir(parents=True, exist_ok=True)
    try:
        with FolderLock(folder):
            claim_output_folder(folder, kind)
            yield folder
    except BaseException:
        if not existed and folder.is_dir():
            (folder / RESULTS_MARKER).unlink(missing_ok=True)
            if not any(folder.iterdir()):
                folder.rmdir()
        raise


def check_output_file(
    out: str | os.PathLike[str],
    force: bool,
    inputs: Iterable[str | os.PathLike[str]] = (),
    suffixes: Iterable[str] = (),
) -> Path:
    """Check that the file ``out`` may be written; return it.

    Refused: a suffix not in ``suffixes`` (when given), a folder, any of ``inputs`` (even
    with ``force``: it would destroy what is being read), an existing file without ``force``.
    """
    path = Path(out)
    allowed = tuple(s.lower() for s in suffixes)
    if allowed and path.suffix.lower() not in allowed:
        raise ResultsError(f"{path}: unsupported file type {path.suffix or '(none)'!r}; "
                           f"use one of {', '.join(allowed)}")
    if path.is_dir():
        raise ResultsError(f"{path}: is a folder, not a file name")
    for source in inputs:
        src = Path(source)
        if src.exists() and path.exists() and os.path.samefile(src, path):
            raise ResultsError(f"{path}: is an input of this command; write elsewhere")
    if path.exists() and not force:
        raise ResultsError(f"{path}: exists; overwrite with force")
    return path


def _now() -> str:
    return datetime.now(timezone.utc).replace(microsecond=0).isoformat()

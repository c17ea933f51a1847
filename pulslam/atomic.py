"""Atomic file writes: a file is either absent, its old version, or complete.

Results and checkpoints are written to a temporary file in the same folder, flushed to
disk and renamed over the target (``os.replace`` is atomic on POSIX), so a kill at any
moment never leaves a half-written file.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any


@contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "w") -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path``; on success rename it over ``path``.

    On an exception the temporary file is removed and ``path`` is untouched.
    """
    target = Path(path)
    with (_replacing(target, prefix=f".{target.name}.", suffix=".tmp") as (fd, _),
          os.fdopen(fd, mode) as handle):
        yield handle
        handle.flush()
        os.fsync(handle.fileno())


def write_text(path: str | os.PathLike[str], text: str) -> None:
    """Atomically write ``text`` (UTF-8) to ``path``."""
    with atomic_open(path, "w") as handle:
        handle.write(text)


def write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Atomically write ``data`` to ``path``."""
    with atomic_open(path, "wb") as handle:
        handle.write(data)


def write_json(path: str | os.PathLike[str], obj: Any) -> None:
    """Atomically write ``obj`` as indented, strict JSON to ``path``.

    Strict: a non-finite float (NaN, ±inf, in lists and NumPy arrays too) is written as
    ``null``, never as the ``NaN`` / ``Infinity`` tokens that other JSON parsers refuse.
    """
    write_text(path, dumps_strict(obj) + "\n")


def dumps_strict(obj: Any, indent: int | None = 2) -> str:
    """``obj`` as strict JSON text: non-finite floats become ``null`` (see :func:`write_json`)."""
    try:  # the common case: nothing to replace, no copy
        return json.dumps(obj, indent=indent, sort_keys=True, allow_nan=False,
                          default=_json_default_strict)
    except ValueError:  # a non-finite float somewhere: copy with nulls
        return json.dumps(finite_or_null(obj), indent=indent, sort_keys=True, allow_nan=False,
                          default=_json_default)


def finite_or_null(obj: Any) -> Any:
    """A copy of ``obj`` (dicts, lists, tuples, NumPy values) with NaN / ±inf as ``None``."""
    import numpy as np

    if isinstance(obj, float | np.floating):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.ndarray):
        return finite_or_null(obj.tolist())
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, dict):
        return {key: finite_or_null(value) for key, value in obj.items()}
    if isinstance(obj, list | tuple):
        return [finite_or_null(value) for value in obj]
    return obj


def write_with(path: str | os.PathLike[str], writer: Callable[[Path], None]) -> None:
    """Atomically produce ``path`` with a ``writer(tmp_path)`` that needs a file name.

    For libraries that only write to a path (matplotlib ``savefig``, torch ``save``): the
    writer writes to a temporary path in the same folder, which is then renamed.
    """
    target = Path(path)
    # the target's suffix kept: writers choose the format by it (savefig)
    with _replacing(target, prefix=f".{target.stem}.", suffix=target.suffix) as (fd, tmp):
        os.close(fd)
        writer(Path(tmp))
        with open(tmp, "rb") as handle:  # on disk before the rename, as in atomic_open
            os.fsync(handle.fileno())


@contextmanager
def _replacing(target: Path, prefix: str, suffix: str) -> Iterator[tuple[int, str]]:
    """A new temporary file beside ``target`` as ``(fd, path)``: renamed over ``target`` when
    the block succeeds, removed when it raises (``target`` untouched)."""
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=target.parent)
    try:
        yield fd, tmp
        _chmod_like_open(tmp)
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _chmod_like_open(path: str) -> None:
    """Give the temporary file the mode ``open()`` would have (0666 less the umask).

    ``mkstemp`` creates files readable by their owner only; results and shipped models must
    be readable like any other file the user writes.
    """
    mask = os.umask(0)
    os.umask(mask)
    os.chmod(path, 0o666 & ~mask)


def _json_default_strict(obj: Any) -> Any:
    value = _json_default(obj)
    if isinstance(value, list | float):  # arrays and NumPy scalars may hold NaN: recheck
        return finite_or_null(value)
    return value


def _json_default(obj: Any) -> Any:
    import numpy as np

    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"cannot serialise {type(obj).__name__} to JSON")

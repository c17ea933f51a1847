"""Reading members of untrusted zip files (model zips, checkpoints) without surprises.

A zip's central directory declares each member's compressed and inflated size. A "zip bomb"
declares (or really has) a huge inflated size behind a small file: 1 GiB of zeros deflates
to about 1 MB. :func:`read_member` checks the declared sizes and the compression ratio
*before* inflating anything, and inflates at most the declared size (``zipfile`` stops there
and checks the CRC), so memory stays bounded by :data:`MAX_MEMBER_BYTES` whatever the file
claims. :func:`load_torch_member` then reads tensors with ``torch.load(weights_only=True)``,
which refuses pickled code, and keeps torch's own warnings out of the user's terminal.
"""

from __future__ import annotations

import io
import os
import warnings
import zipfile
from pathlib import Path
from typing import Any

from pulslam.errors import CheckpointError

MAX_MEMBER_BYTES = 256 * 1024 * 1024
"""Largest inflated member read (256 MiB; the paper's policy weights are about 40 KB)."""

MAX_RATIO = 200.0
"""Largest inflated / compressed ratio accepted for members over :data:`RATIO_FREE_BYTES`.
Trained weights barely compress (about 1.1:1); deflate reaches about 1000:1 on zeros."""

RATIO_FREE_BYTES = 1024 * 1024
"""Members up to this inflated size are not ratio-checked (small files compress freely)."""


def member_info(archive: zipfile.ZipFile, name: str, source: Path) -> zipfile.ZipInfo:
    """The directory entry of ``name``, refused if missing or oversized / overcompressed."""
    try:
        info = archive.getinfo(name)
    except KeyError:
        raise CheckpointError(f"{source}: has no {name!r} member (not a stable-baselines3 "
                              "model zip)") from None
    if info.file_size > MAX_MEMBER_BYTES:
        raise CheckpointError(
            f"{source}: member {name!r} inflates to {info.file_size} bytes, over the limit of "
            f"{MAX_MEMBER_BYTES}; refused before reading"
        )
    if info.file_size > RATIO_FREE_BYTES:
        ratio = info.file_size / max(1, info.compress_size)
        if ratio > MAX_RATIO:
            raise CheckpointError(
                f"{source}: member {name!r} is compressed {ratio:.0f}:1 ({info.compress_size} "
                f"→ {info.file_size} bytes), over the limit of {MAX_RATIO:.0f}:1 (a zip bomb?); "
                "refused before reading"
            )
    return info


def read_member(path: str | os.PathLike[str], name: str) -> bytes:
    """The bytes of member ``name`` of the zip ``path``, checked by :func:`member_info` first.

    Raises:
        CheckpointError: not a zip, no such member, oversized, overcompressed or corrupt.
    """
    source = Path(path)
    try:
        with zipfile.ZipFile(source) as archive:
            info = member_info(archive, name, source)
            with archive.open(info) as handle:
                data = handle.read(MAX_MEMBER_BYTES + 1)
    except zipfile.BadZipFile as err:
        raise CheckpointError(f"{source}: not a valid zip file ({err})") from None
    except (OSError, EOFError, ValueError, NotImplementedError) as err:  # truncated, corrupt
        raise CheckpointError(f"{source}: member {name!r} cannot be read ({err})") from None
    if len(data) > MAX_MEMBER_BYTES:
        raise CheckpointError(f"{source}: member {name!r} exceeds {MAX_MEMBER_BYTES} bytes")
    return data


def load_torch_member(path: str | os.PathLike[str], name: str) -> Any:
    """Tensors (state dicts) of the torch file ``name`` inside the zip ``path``, weights only.

    Raises:
        CheckpointError: see :func:`read_member`; also a member that is not plain weights (a
            pickle with code is refused by ``weights_only=True``).
    """
    import torch

    raw = read_member(path, name)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the error line says it all
            return torch.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises several types for a corrupt / unsafe pickle
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise CheckpointError(f"{path}: {name} cannot be read as weights ({first})") from None

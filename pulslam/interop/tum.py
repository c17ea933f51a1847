"""TUM RGB-D trajectory files: ``timestamp tx ty tz qx qy qz qw`` per line.

The format (Sturm et al., 2012) is what ``evo`` and the TUM benchmark tools read. A planar
pose ``(x, y, theta)`` (world frame, metres, radians) is written as the translation
``(x, y, 0)`` and the unit quaternion of a rotation by ``theta`` about ``z``:
``(qx, qy, qz, qw) = (0, 0, sin(theta/2), cos(theta/2))``. Reading takes the yaw of the
quaternion (any tilt is dropped) and ignores ``tz``. Lines starting with ``#`` and blank
lines are comments. Numbers are written with 17 significant digits, so a write → read
round trip is exact for positions and time stamps and exact to rounding (≈1e-16 rad) for
headings.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np

from pulslam.atomic import write_text
from pulslam.errors import DataFormatError, InvalidArgumentError
from pulslam.types import FloatArray, wrap_angle

HEADER = "# timestamp tx ty tz qx qy qz qw"


def yaw_to_quaternion(theta: FloatArray) -> FloatArray:
    """``(K, 4) float64`` quaternions ``(qx, qy, qz, qw)`` of rotations by ``theta`` about z.

    ``theta``: ``(K,)`` radians. ``qw >= 0`` (the sign is normalised).
    """
    half = 0.5 * np.asarray(wrap_angle(np.asarray(theta, dtype=np.float64)), dtype=np.float64)
    q = np.zeros((half.size, 4), dtype=np.float64)
    q[:, 2] = np.sin(half).ravel()
    q[:, 3] = np.cos(half).ravel()
    return q


def quaternion_to_yaw(q: FloatArray) -> FloatArray:
    """``(K,) float64`` yaw in (−π, π] of quaternions ``q``: ``(K, 4)`` as ``(qx, qy, qz, qw)``.

    Uses the ZYX Euler yaw ``atan2(2(qw qz + qx qy), 1 − 2(qy² + qz²))``, so it works for
    non-unit and slightly tilted quaternions too.
    """
    q = np.atleast_2d(np.asarray(q, dtype=np.float64))
    qx, qy, qz, qw = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    yaw = np.arctan2(2.0 * (qw * qz + qx * qy), qw * qw + qx * qx - qy * qy - qz * qz)
    return np.asarray(wrap_angle(yaw), dtype=np.float64).reshape(-1)


def format_tum(stamps: FloatArray, poses: FloatArray) -> str:
    """The text of a TUM file for ``stamps`` ``(K,)`` s and planar ``poses`` ``(K, 3)``."""
    stamps = np.asarray(stamps, dtype=np.float64).reshape(-1)
    poses = np.asarray(poses, dtype=np.float64)
    if poses.ndim != 2 or poses.shape[1] != 3:
        raise InvalidArgumentError(f"poses must have shape (K, 3), got {poses.shape}")
    if stamps.shape[0] != poses.shape[0]:
        raise InvalidArgumentError(
            f"{stamps.shape[0]} time stamps for {poses.shape[0]} poses; need one per pose"
        )
    if not (np.all(np.isfinite(stamps)) and np.all(np.isfinite(poses))):
        raise InvalidArgumentError("time stamps and poses must be finite")
    q = yaw_to_quaternion(poses[:, 2])
    lines = [HEADER]
    for t, p, qq in zip(stamps, poses, q, strict=True):
        values = (t, p[0], p[1], 0.0, qq[0], qq[1], qq[2], qq[3])
        lines.append(" ".join(format(float(v), ".17g") for v in values))
    return "\n".join(lines) + "\n"


def write_tum(
    path: str | os.PathLike[str], stamps: FloatArray, poses: FloatArray
) -> Path:
    """Atomically write a TUM trajectory file and return its path.

    Args:
        path: target file (``.tum`` or ``.txt`` by convention).
        stamps: ``(K,) float64`` time stamps, seconds.
        poses: ``(K, 3) float64`` planar poses ``(x, y, theta)`` in the world frame.
    """
    text = format_tum(stamps, poses)
    write_text(path, text)
    return Path(path)


def _read_text(path: Path) -> str:
    """The file's text; :class:`DataFormatError` naming it if unreadable or not UTF-8."""
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise DataFormatError(f"{path}: not a UTF-8 text file (expected TUM poses)") from None
    except OSError as err:
        raise DataFormatError(f"{path}: cannot read TUM file: {err.strerror or err}") from None


def read_tum(path: str | os.PathLike[str]) -> tuple[FloatArray, FloatArray]:
    """Read a TUM trajectory file.

    Returns:
        ``(stamps, poses)``: ``(K,) float64`` seconds and ``(K, 3) float64`` planar poses
        ``(x, y, yaw)`` in the file's world frame (``tz`` and tilt are dropped).

    Raises:
        DataFormatError: a line does not hold 8 numbers (the message names file and line).
    """
    path = Path(path)
    stamps: list[float] = []
    rows: list[list[float]] = []
    with io.StringIO(_read_text(path)) as handle:
        for lineno, raw in enumerate(handle, start=1):
            line = raw.strip()
            if not line or line.startswith("#"):
                continue
            parts = line.replace(",", " ").split()
            if len(parts) != 8:
                raise DataFormatError(
                    f"{path}:{lineno}: expected 8 numbers "
                    f"(timestamp tx ty tz qx qy qz qw), got {len(parts)}"
                )
            try:
                values = [float(p) for p in parts]
            except ValueError:
                raise DataFormatError(f"{path}:{lineno}: not a number in {line!r}") from None
            if not all(np.isfinite(values)):
                raise DataFormatError(f"{path}:{lineno}: non-finite value in {line!r}")
            stamps.append(values[0])
            rows.append(values[1:])
    if not rows:
        return np.zeros(0, dtype=np.float64), np.zeros((0, 3), dtype=np.float64)
    data = np.asarray(rows, dtype=np.float64)
    yaw = quaternion_to_yaw(data[:, 3:7])
    poses = np.column_stack((data[:, 0], data[:, 1], yaw))
    return np.asarray(stamps, dtype=np.float64), poses

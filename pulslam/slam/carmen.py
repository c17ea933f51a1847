"""Reader of CARMEN log files (``ODOM`` and ``FLASER`` lines; plain text or gzip).

Line formats (whitespace separated; ``#`` starts a comment line)::

    ODOM x y theta tv rv accel timestamp [hostname logger_timestamp]
    FLASER n r_1 … r_n x y theta odom_x odom_y odom_theta timestamp [hostname logger_timestamp]

Poses are world-frame ``(x, y, theta)`` in metres and radians; ``FLASER``'s first pose is
the laser's (corrected) pose, the second the odometry pose. Logs of the newer CARMEN format
carry their scans as ``ROBOTLASER1`` lines instead::

    ROBOTLASER1 laser_type start_angle fov resolution max_range accuracy remission_mode
        n r_1 … r_n m e_1 … e_m laser_x laser_y laser_theta robot_x robot_y robot_theta
        tv rv forward_safety side_safety turn_axis timestamp [hostname logger_timestamp]

(older writers leave out the remissions ``m e_1 … e_m`` and ``turn_axis``; both are read).
They are used when the log has no ``FLASER`` line (a log with both keeps ``FLASER`` and
counts the others as skipped): the laser pose is the reference, the robot pose the odometry,
the beams lie ``start_angle + k · resolution`` and readings ≥ ``max_range`` mean no return.
Other message types (``PARAM``, ``SYNC``, ``NEFF``, ``RLASER``, ``TRUEPOS``, …) are skipped
and counted.

Beam geometry: old-style ``FLASER`` lines do not carry their field of view. The reader
assumes ``n`` beams over ``fov`` (default π, the front 180°) from ``start_angle`` (default
``−fov/2``), beam ``k`` at ``start_angle + k · step`` with the step of GMapping's CARMEN
reader, which made the corrected poses of these logs:

* ``n`` even: ``step = fov / n`` (Intel's 180 beams: 1° apart, −90° … +89°);
* ``n`` odd: ``step = fov / (n − 1)``, the first and last beam on the ends of the fov (a
  SICK's 181 or 361 beams: 1° or 0.5° apart, −90° … +90°). Spreading 361 beams ``fov / n``
  apart instead shrinks the scan by 0.28 %: 4 cm at 15 m, and a heading bias in every turn.

A ``PARAM laser_front_laser_resolution`` line (degrees, CARMEN's laser module) fixes the
step instead, and ``beam_step`` fixes it whatever the log says. Any beam count works.

No return: SICK scanners report their maximum reading (81.83 m in the Intel log, 50 m in
ACES) when nothing is hit. By default the largest reading that occurs in the log is taken as
that code (a ``ROBOTLASER1`` line's own ``max_range``): readings ≥ it become ``inf`` and the
scans' ``range_max`` is set just below it. Pass ``no_return`` to fix the value instead.
"""

from __future__ import annotations

import gzip
import math
import os
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pulslam.errors import DataFormatError, InvalidArgumentError
from pulslam.types import FloatArray, Pose, Scan

MAX_LOG_BYTES = 1 << 30
"""Largest (decompressed) CARMEN log accepted, 1 GiB: the public logs are tens of MB, and a
small gzip "bomb" would otherwise be inflated into memory whole."""

MAX_COORDINATE = 1e6
"""Largest |x|, |y| of a pose accepted, m (1,000 km): beyond it a value is corrupt, and GTSAM
cannot solve a graph that mixes it with centimetre increments."""

MAX_ANGLE = 1e3
"""Largest |theta| accepted, rad (logs store wrapped or slightly unwrapped headings)."""

MIN_RANGE = 0.02
"""Default smallest valid reading, m: shorter ones are error codes, not surfaces."""

MAX_RANGE = 1e4
"""Largest range reading accepted, m (SICK scanners report at most about 82 m)."""

MAX_STAMP = 1e12
"""Largest |time stamp| accepted, s (Unix times are about 1.7e9 s)."""

_POSE_FIELDS = ("x", "y", "theta")


@dataclass(frozen=True)
class CarmenLaser:
    """One ``FLASER`` line.

    Attributes:
        scan: the scan (robot-frame beam angles, ``inf`` = no return).
        pose: ``(3,)`` laser pose of the line (the log's corrected pose in the Intel log).
        odom_pose: ``(3,)`` odometry pose of the line.
        time: time stamp, s.
        line: 1-based line number in the file.
    """

    scan: Scan
    pose: Pose
    odom_pose: Pose
    time: float
    line: int


@dataclass(frozen=True)
class CarmenOdometry:
    """One ``ODOM`` line: ``pose`` ``(3,)``, velocities ``tv`` [m/s], ``rv`` [rad/s], time."""

    pose: Pose
    tv: float
    rv: float
    time: float
    line: int


@dataclass(frozen=True)
class CarmenLog:
    """A parsed log: laser scans and odometry in file order, and what was skipped.

    Attributes:
        path: the file read.
        lasers: ``FLASER`` records.
        odometry: ``ODOM`` records.
        skipped: ``{message type: count}`` of lines that were not ``ODOM`` / ``FLASER``.
        no_return: the reading treated as "no return", m.
    """

    path: Path
    lasers: list[CarmenLaser]
    odometry: list[CarmenOdometry]
    skipped: dict[str, int]
    no_return: float

    def reference_poses(self) -> FloatArray:
        """``(K, 3)`` the laser pose of every scan (the reference trajectory)."""
        return np.array([las.pose for las in self.lasers], dtype=np.float64).reshape(-1, 3)

    def times(self) -> FloatArray:
        """``(K,)`` scan time stamps, s."""
        return np.array([las.time for las in self.lasers], dtype=np.float64)


def _read_lines(path: Path) -> list[str]:
    try:
        with open(path, "rb") as handle:
            magic = handle.read(2)
    except OSError as err:
        raise DataFormatError(f"{path}: cannot read CARMEN log: {err.strerror}") from None
    if magic == b"\x1f\x8b":
        try:
            with gzip.open(path, "rb") as handle:
                data = handle.read(MAX_LOG_BYTES + 1)
        except (EOFError, gzip.BadGzipFile, zlib.error) as err:
            raise DataFormatError(
                f"{path}: gzip data is truncated or corrupt ({err}); re-download the log"
            ) from None
    else:
        with open(path, "rb") as handle:
            data = handle.read(MAX_LOG_BYTES + 1)
    if len(data) > MAX_LOG_BYTES:
        raise DataFormatError(f"{path}: CARMEN log larger than the limit of {MAX_LOG_BYTES} "
                              "bytes (decompressed)")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    return text.splitlines()


def _floats(tokens: list[str], path: Path, lineno: int, what: str) -> list[float]:
    out = []
    for tok in tokens:
        try:
            v = float(tok)
        except ValueError:
            raise DataFormatError(
                f"{path}:{lineno}: {what}: {tok!r} is not a number"
            ) from None
        if not math.isfinite(v):
            raise DataFormatError(f"{path}:{lineno}: {what}: value {tok!r} is not finite")
        out.append(v)
    return out


def _check_range(
    values: list[float], names: tuple[str, ...], limits: tuple[float, ...], path: Path,
    lineno: int, what: str,
) -> None:
    """Refuse a value whose magnitude exceeds its field's limit (a corrupt number)."""
    for v, name, limit in zip(values, names, limits, strict=True):
        if abs(v) > limit:
            raise DataFormatError(
                f"{path}:{lineno}: {what} field {name} = {v!r} is beyond ±{limit:g}; "
                "the line is corrupt"
            )


def _pose_limits() -> tuple[float, float, float]:
    return (MAX_COORDINATE, MAX_COORDINATE, MAX_ANGLE)


@dataclass(frozen=True)
class _RawScan:
    """A scan line as parsed, before the no-return code and the beam angles are applied."""

    ranges: FloatArray
    pose: Pose
    odom_pose: Pose
    time: float
    line: int
    angles: FloatArray | None = None
    max_range: float = 0.0


def _beam_count(tokens: list[str], index: int, path: Path, lineno: int, what: str) -> int:
    if len(tokens) <= index:
        raise DataFormatError(f"{path}:{lineno}: {what} has no beam count")
    try:
        n = int(tokens[index])
    except ValueError:
        raise DataFormatError(
            f"{path}:{lineno}: {what} beam count {tokens[index]!r} is not an integer"
        ) from None
    if n < 1:
        raise DataFormatError(f"{path}:{lineno}: {what} beam count {n} must be ≥ 1")
    return n


def _ranges(values: list[float], path: Path, lineno: int, what: str) -> FloatArray:
    ranges = np.array(values, dtype=np.float64)
    if np.any(ranges < 0):
        raise DataFormatError(f"{path}:{lineno}: {what} has a negative range")
    if np.any(ranges > MAX_RANGE):
        k = int(np.argmax(ranges > MAX_RANGE))
        raise DataFormatError(
            f"{path}:{lineno}: {what} range r_{k + 1} = {ranges[k]!r} is beyond "
            f"{MAX_RANGE:g} m; the line is corrupt"
        )
    return ranges


def _robot_laser(tokens: list[str], path: Path, lineno: int) -> _RawScan:
    """One ``ROBOTLASER1`` line (module doc), with or without remissions and turn axis."""
    what = "ROBOTLASER1"
    if len(tokens) < 9:
        raise DataFormatError(
            f"{path}:{lineno}: ROBOTLASER1 needs laser_type start_angle fov resolution "
            f"max_range accuracy remission_mode and a beam count, got {len(tokens) - 1} fields"
        )
    start, fov, res, max_range = _floats(tokens[2:6], path, lineno, what)
    if not (0.0 < res <= math.radians(10.0)) or not (0.0 < fov <= 2.0 * math.pi + 1e-6):
        raise DataFormatError(
            f"{path}:{lineno}: ROBOTLASER1 resolution {res!r} rad / fov {fov!r} rad: expected "
            "a resolution in (0, 10°] and a fov in (0, 2π]"
        )
    n = _beam_count(tokens, 8, path, lineno, what)
    rest = tokens[9 + n:]
    try:
        m = int(rest[0]) if rest else -1
    except ValueError:
        m = -1
    # The layouts after the ranges: remissions, 6 poses, tv rv fsd ssd turn_axis, timestamp;
    # or (older writers) 6 poses, tv rv fsd ssd, timestamp. A laser x of exactly "0" looks
    # like an empty remission list, so the first layout that parses wins.
    layouts = [(1 + m, 12)] if m >= 0 and len(rest) >= 1 + m + 12 else []
    if len(rest) >= 11:
        layouts.append((0, 11))
    if not layouts:
        raise DataFormatError(
            f"{path}:{lineno}: ROBOTLASER1 with {n} beams needs {n} ranges, the remissions, "
            f"6 pose values, 5 motion values and a timestamp; got {len(tokens) - 1} fields"
        )
    ranges = _ranges(_floats(tokens[9:9 + n], path, lineno, what), path, lineno, what)
    for k, (skip, tail) in enumerate(layouts):
        try:
            v = _floats(rest[skip:skip + tail], path, lineno, what)
            break
        except DataFormatError:
            if k == len(layouts) - 1:
                raise
    stamp = v[tail - 1]
    _check_range([*v[0:6], stamp],
                 ("laser_x", "laser_y", "laser_theta", "robot_x", "robot_y", "robot_theta",
                  "timestamp"),
                 (*_pose_limits(), *_pose_limits(), MAX_STAMP), path, lineno, what)
    angles = start + np.arange(n) * res
    return _RawScan(ranges, np.array(v[0:3]), np.array(v[3:6]), stamp, lineno, angles,
                    max(max_range, 0.0))


def _resolution_param(token: str, path: Path, lineno: int) -> float:
    """The beam step (rad) of a ``PARAM laser_front_laser_resolution`` value in degrees."""
    try:
        deg = float(token)
    except ValueError:
        deg = math.nan
    if not (0.0 < deg <= 10.0):
        raise DataFormatError(
            f"{path}:{lineno}: PARAM laser_front_laser_resolution = {token!r} is not an angle "
            "in (0, 10] degrees; pass beam_step to read the log anyway"
        )
    return math.radians(deg)


def beam_angles(n: int, fov: float, start: float, step: float | None = None) -> FloatArray:
    """``(n,)`` robot-frame angles of an ``FLASER`` line's ``n`` beams (module doc).

    Args:
        n: beam count (≥ 1).
        fov: the angle the beams cover, rad.
        start: angle of the first beam, rad.
        step: angle between beams; ``None`` = ``fov / (n − 1)`` for odd ``n`` > 1 and a fov
            below a full turn (both ends of the fov carry a beam), else ``fov / n``.
    """
    if step is None:
        ends = n % 2 == 1 and n > 1 and fov < 2.0 * math.pi
        step = fov / (n - 1) if ends else fov / n
    return start + np.arange(n) * step


def read_carmen(
    path: str | os.PathLike[str],
    *,
    fov: float = math.pi,
    start_angle: float | None = None,
    no_return: float | None = None,
    range_min: float = MIN_RANGE,
    beam_step: float | None = None,
) -> CarmenLog:
    """Parse a CARMEN log (``.log`` or gzip-compressed, detected from the content).

    Args:
        path: the file.
        fov: field of view of the ``FLASER`` beams, rad (see the module doc; ``fov``,
            ``start_angle`` and ``beam_step`` do not apply to ``ROBOTLASER1`` lines, which
            carry their own geometry).
        start_angle: angle of the first beam, rad; default ``−fov/2``.
        no_return: reading meaning "no return", m; default = the log's largest reading.
        range_min: smallest valid range, m: shorter readings are kept as given, and
            :meth:`Scan.points` and the grid skip them. The default, 2 cm, leaves out the
            zero and error-code readings some lasers log (a Hokuyo's 0–19 mm), which would
            otherwise be a cluster of points at the sensor that moves with it.
        beam_step: angle between neighbouring beams, rad; default the log's
            ``laser_front_laser_resolution`` parameter, else from the beam count (see the
            module doc, :func:`beam_angles`).

    Raises:
        DataFormatError: unreadable file, truncated gzip, or a malformed ``ODOM`` /
            ``FLASER`` line, or a ``laser_front_laser_resolution`` that is not an angle in
            (0°, 10°] (the message names the line number and field): too few fields,
            a value that is not a finite number, a negative range, or a value beyond
            :data:`MAX_COORDINATE` / :data:`MAX_ANGLE` / :data:`MAX_RANGE` /
            :data:`MAX_STAMP`.
    """
    p = Path(path)
    if not fov > 0 or not math.isfinite(fov):
        raise InvalidArgumentError(f"fov must be a positive angle in rad, got {fov!r}")
    if beam_step is not None and not (beam_step > 0 and math.isfinite(beam_step)):
        raise InvalidArgumentError(f"beam_step must be a positive angle in rad, got "
                                   f"{beam_step!r}")
    start = -0.5 * fov if start_angle is None else float(start_angle)
    logged_step: float | None = None
    raw_lasers: list[_RawScan] = []
    robot_lasers: list[_RawScan] = []
    odometry: list[CarmenOdometry] = []
    skipped: dict[str, int] = {}
    for lineno, line in enumerate(_read_lines(p), start=1):
        tokens = line.split()
        if not tokens or tokens[0].startswith("#"):
            continue
        kind = tokens[0]
        if kind == "ODOM":
            if len(tokens) < 8:
                raise DataFormatError(
                    f"{p}:{lineno}: ODOM needs x y theta tv rv accel timestamp, got "
                    f"{len(tokens) - 1} fields"
                )
            v = _floats(tokens[1:8], p, lineno, "ODOM")
            _check_range([*v[0:3], v[6]], (*_POSE_FIELDS, "timestamp"),
                         (*_pose_limits(), MAX_STAMP), p, lineno, "ODOM")
            odometry.append(CarmenOdometry(pose=np.array(v[0:3]), tv=v[3], rv=v[4], time=v[6],
                                           line=lineno))
        elif kind == "FLASER":
            n = _beam_count(tokens, 1, p, lineno, kind)
            need = 2 + n + 7
            if len(tokens) < need:
                raise DataFormatError(
                    f"{p}:{lineno}: FLASER with {n} beams needs {n} ranges, 6 pose values and "
                    f"a timestamp ({need - 1} fields), got {len(tokens) - 1}"
                )
            v = _floats(tokens[2:need], p, lineno, "FLASER")
            ranges = _ranges(v[:n], p, lineno, kind)
            _check_range(v[n:n + 7],
                         (*_POSE_FIELDS, "odom_x", "odom_y", "odom_theta", "timestamp"),
                         (*_pose_limits(), *_pose_limits(), MAX_STAMP), p, lineno, "FLASER")
            raw_lasers.append(_RawScan(ranges, np.array(v[n:n + 3]), np.array(v[n + 3:n + 6]),
                                       v[n + 6], lineno))
        elif kind == "ROBOTLASER1":
            robot_lasers.append(_robot_laser(tokens, p, lineno))
        else:
            skipped[kind] = skipped.get(kind, 0) + 1
            if (kind == "PARAM" and beam_step is None and len(tokens) >= 3
                    and tokens[1] == "laser_front_laser_resolution"):
                logged_step = _resolution_param(tokens[2], p, lineno)
    if beam_step is None:
        beam_step = logged_step
    if raw_lasers and robot_lasers:
        skipped["ROBOTLASER1"] = len(robot_lasers)
    elif robot_lasers:
        raw_lasers = robot_lasers
    log_code = no_return if no_return is not None else max(
        (float(r.ranges.max()) for r in raw_lasers), default=float("inf"))
    lasers: list[CarmenLaser] = []
    angle_cache: dict[int, FloatArray] = {}
    for raw in raw_lasers:
        n = len(raw.ranges)
        if raw.angles is not None:
            angles = raw.angles
        else:
            if n not in angle_cache:
                angle_cache[n] = beam_angles(n, fov, start, beam_step)
            angles = angle_cache[n]
        # A line's own maximum range (ROBOTLASER1) is its no-return code unless one is given.
        code = raw.max_range if raw.max_range and no_return is None else log_code
        r = np.where(raw.ranges >= code, np.inf, raw.ranges)
        range_max = float(np.nextafter(code, 0.0)) if math.isfinite(code) else 1e9
        scan = Scan(ranges=r, angles=angles, time=raw.time, range_min=range_min,
                    range_max=range_max)
        lasers.append(CarmenLaser(scan=scan, pose=raw.pose, odom_pose=raw.odom_pose,
                                  time=raw.time, line=raw.line))
    return CarmenLog(path=p, lasers=lasers, odometry=odometry, skipped=skipped,
                     no_return=float(log_code))

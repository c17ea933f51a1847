"""Reading g2o / TORO planar pose-graph files (see :mod:`pulslam.interop.g2o`).

Every number is checked: finite, coordinates and measurements within
:data:`MAX_G2O_VALUE`, information entries within :data:`MAX_G2O_INFORMATION`, vertex ids
non-negative 64-bit integers. A value outside these bounds is refused naming the file and
line, so no optimiser downstream sees an infinite cost.
"""

from __future__ import annotations

import io
import math
import os
import warnings
from collections import deque
from pathlib import Path

import numpy as np

from pulslam.errors import DataFormatError
from pulslam.interop.g2o_graph import (
    SUPPORTED_TYPES,
    G2oWarning,
    IntArray,
    PoseGraph2D,
    information_from_upper,
)
from pulslam.types import FloatArray, wrap_angle

MAX_G2O_VALUE = 1e9
"""Largest magnitude of a pose coordinate or measurement, m or rad (a million km)."""

MAX_G2O_INFORMATION = 1e15
"""Largest magnitude of an information-matrix entry (σ down to about 3·10⁻⁸)."""

MAX_VERTEX_ID = 2**63 - 1
"""Largest vertex id (ids are stored as signed 64-bit integers)."""


def _floats(parts: list[str], path: Path, lineno: int, limit: float = MAX_G2O_VALUE
            ) -> list[float]:
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise DataFormatError(f"{path}:{lineno}: not a number in {' '.join(parts)!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise DataFormatError(f"{path}:{lineno}: non-finite value in {' '.join(parts)!r}")
    for text, value in zip(parts, values, strict=True):
        if abs(value) > limit:
            raise DataFormatError(f"{path}:{lineno}: value {text} is beyond ±{limit:g}")
    return values


def _vertex_id(text: str, path: Path, lineno: int) -> int:
    if len(text.lstrip("+-")) > 19:  # before int(): Python refuses very long digit strings
        raise DataFormatError(f"{path}:{lineno}: vertex id {text[:24]!r}… is larger than "
                              f"{MAX_VERTEX_ID}")
    try:
        value = int(text)
    except ValueError:
        raise DataFormatError(f"{path}:{lineno}: vertex id {text!r} is not an integer") from None
    if value < 0:
        raise DataFormatError(f"{path}:{lineno}: vertex id {value} is negative")
    if value > MAX_VERTEX_ID:
        raise DataFormatError(f"{path}:{lineno}: vertex id {value} is larger than "
                              f"{MAX_VERTEX_ID}")
    return value


def _is_positive_definite(info: FloatArray) -> bool:
    try:
        np.linalg.cholesky(info)
    except np.linalg.LinAlgError:
        return False
    return True


def _read_text(path: Path) -> str:
    """The file's text; :class:`DataFormatError` naming it if unreadable or not UTF-8."""
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise DataFormatError(f"{path}: not a UTF-8 text file (expected a g2o file)") from None
    except OSError as err:
        raise DataFormatError(f"{path}: cannot read g2o file: {err.strerror or err}") from None


def read_g2o(path: str | os.PathLike[str], *, ignore_unknown: bool = False) -> PoseGraph2D:
    """Read a planar g2o file.

    Args:
        path: the ``.g2o`` file.
        ignore_unknown: skip lines of unknown type (one :class:`G2oWarning` lists them)
            instead of raising.

    Raises:
        DataFormatError: unknown line type (unless ignored), wrong field count, bad number,
            duplicate vertex, information matrix not positive definite, an edge naming a
            vertex that has no ``VERTEX_SE2`` line, or a file without edges and vertices.
            The message names file and line.
    """
    path = Path(path)
    vertices: dict[int, tuple[list[float], int]] = {}
    edges: list[tuple[int, int]] = []
    edge_lines: list[int] = []
    meas: list[list[float]] = []
    infos: list[FloatArray] = []
    fixed: list[tuple[int, int]] = []
    skipped: list[tuple[int, str]] = []
    with io.StringIO(_read_text(path)) as handle:
        for lineno, raw in enumerate(handle, start=1):
            line = raw.split("#", 1)[0].strip()
            if not line:
                continue
            parts = line.split()
            kind = parts[0]
            if kind in ("VERTEX_SE2", "VERTEX2"):
                if len(parts) != 5:
                    raise DataFormatError(f"{path}:{lineno}: {kind} needs 4 fields "
                                          f"(id x y theta), got {len(parts) - 1}")
                vid = _vertex_id(parts[1], path, lineno)
                if vid in vertices:
                    raise DataFormatError(f"{path}:{lineno}: vertex {vid} defined again "
                                          f"(first on line {vertices[vid][1]})")
                vertices[vid] = (_floats(parts[2:5], path, lineno), lineno)
            elif kind in ("EDGE_SE2", "EDGE2"):
                if len(parts) != 12:
                    order = "Ixx Ixy Iyy Itt Ixt Iyt" if kind == "EDGE2" else \
                        "I11 I12 I13 I22 I23 I33"
                    raise DataFormatError(
                        f"{path}:{lineno}: {kind} needs 11 fields "
                        f"(i j dx dy dtheta {order}), got {len(parts) - 1}"
                    )
                i = _vertex_id(parts[1], path, lineno)
                j = _vertex_id(parts[2], path, lineno)
                if i == j:
                    raise DataFormatError(f"{path}:{lineno}: edge from vertex {i} to itself")
                values = (_floats(parts[3:6], path, lineno)
                          + _floats(parts[6:12], path, lineno, MAX_G2O_INFORMATION))
                info = information_from_upper(np.asarray(values[3:9]), toro=kind == "EDGE2")
                if not _is_positive_definite(info):
                    raise DataFormatError(f"{path}:{lineno}: information matrix of edge "
                                          f"({i}, {j}) is not positive definite: {values[3:9]}")
                edges.append((i, j))
                edge_lines.append(lineno)
                meas.append(values[0:3])
                infos.append(info)
            elif kind == "FIX":
                if len(parts) < 2:
                    raise DataFormatError(f"{path}:{lineno}: FIX needs at least one vertex id")
                fixed.extend((_vertex_id(p, path, lineno), lineno) for p in parts[1:])
            elif ignore_unknown:
                skipped.append((lineno, kind))
            else:
                raise DataFormatError(
                    f"{path}:{lineno}: unknown g2o line type {kind!r}; supported: "
                    f"{', '.join(SUPPORTED_TYPES)} (pass --ignore-unknown to skip such lines)"
                )
    if skipped:
        warnings.warn(_skipped_message(path, skipped), G2oWarning, stacklevel=2)
    if not edges and not vertices:
        raise DataFormatError(f"{path}: no VERTEX_SE2 or EDGE_SE2 lines")

    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    z = np.asarray(meas, dtype=np.float64).reshape(-1, 3)
    info_arr = np.asarray(infos, dtype=np.float64).reshape(-1, 3, 3)
    composed = not vertices
    if composed:
        ids = np.unique(e)
        poses = compose_initial_guess(ids, e, z)
    else:
        for (i, j), lineno in zip(edges, edge_lines, strict=True):
            for v in (i, j):
                if v not in vertices:
                    raise DataFormatError(f"{path}:{lineno}: edge ({i}, {j}) names vertex {v}, "
                                          "which has no VERTEX_SE2 line")
        ids = np.asarray(sorted(vertices), dtype=np.int64)
        poses = np.asarray([vertices[int(v)][0] for v in ids], dtype=np.float64)
        poses[:, 2] = wrap_angle(poses[:, 2])
    known = set(ids.tolist())
    for vid, lineno in fixed:
        if vid not in known:
            raise DataFormatError(f"{path}:{lineno}: FIX names vertex {vid}, which is not in "
                                  "the graph")
    fixed_ids = tuple(dict.fromkeys(v for v, _ in fixed))
    return PoseGraph2D(ids, poses, e, z, info_arr, fixed_ids, composed, tuple(skipped))


def _skipped_message(path: Path, skipped: list[tuple[int, str]]) -> str:
    by_type: dict[str, list[int]] = {}
    for lineno, kind in skipped:
        by_type.setdefault(kind, []).append(lineno)
    parts = []
    for kind, lines in by_type.items():
        shown = ", ".join(str(n) for n in lines[:5]) + (", …" if len(lines) > 5 else "")
        parts.append(f"{kind} ×{len(lines)} (line {shown})")
    return f"{path}: skipped {len(skipped)} line(s) of unknown type: " + "; ".join(parts)


def compose_initial_guess(ids: IntArray, edges: IntArray, measurements: FloatArray) -> FloatArray:
    """``(N, 3)`` initial poses composed from the edge measurements.

    Breadth-first from the smallest id (placed at the origin), taking odometry edges
    (``|i − j| = 1``) before the others, so a chain with loop closures is dead-reckoned.

    Raises:
        DataFormatError: a vertex is not connected to the smallest id.
    """
    from pulslam.types import between, compose

    index = {int(v): k for k, v in enumerate(ids)}
    adjacency: list[list[tuple[int, int]]] = [[] for _ in ids]
    for m in range(edges.shape[0]):
        a, b = index[int(edges[m, 0])], index[int(edges[m, 1])]
        adjacency[a].append((m, b))
        adjacency[b].append((m, a))
    # 0-1 breadth-first search: odometry edges cost 0, other edges 1, so every vertex is
    # reached through the fewest loop closures.
    poses = np.full((len(ids), 3), np.nan, dtype=np.float64)
    cost = np.full(len(ids), np.iinfo(np.int64).max, dtype=np.int64)
    parent: list[tuple[int, int]] = [(-1, -1)] * len(ids)
    done = np.zeros(len(ids), dtype=bool)
    cost[0] = 0
    queue = deque([0])
    origin = np.zeros(3, dtype=np.float64)
    while queue:
        a = queue.popleft()
        if done[a]:
            continue
        done[a] = True
        m, prev = parent[a]
        if m < 0:
            poses[a] = origin
        elif index[int(edges[m, 0])] == prev:
            poses[a] = compose(poses[prev], measurements[m])
        else:
            poses[a] = compose(poses[prev], between(measurements[m], origin))
        for m, b in adjacency[a]:
            w = 0 if abs(int(edges[m, 1] - edges[m, 0])) == 1 else 1
            if not done[b] and cost[a] + w < cost[b]:
                cost[b] = cost[a] + w
                parent[b] = (m, a)
                if w == 0:
                    queue.appendleft(b)
                else:
                    queue.append(b)
    missing = ids[np.isnan(poses[:, 0])]
    if missing.size:
        raise DataFormatError(
            f"graph is not connected: {missing.size} vertices (e.g. {missing[:5].tolist()}) "
            f"cannot be reached from vertex {int(ids[0])}"
        )
    return poses

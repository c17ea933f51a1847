"""g2o planar pose graphs: read, write and optimise with GTSAM.

Supported line types (the 2D subset of g2o's text format)::

    VERTEX_SE2 id x y theta
    EDGE_SE2   i j dx dy dtheta  I11 I12 I13 I22 I23 I33
    FIX        id [id ...]

``VERTEX_SE2`` is a pose in the world frame (metres, radians). ``EDGE_SE2`` measures pose
``j`` in the frame of pose ``i`` (``z = x_i⁻¹ ⊕ x_j``) with a 3×3 information matrix over
``(x, y, theta)`` given as its upper triangle in row-major order. ``FIX`` holds a vertex at
its initial value (the gauge). ``#`` starts a comment. The older TORO lines ``VERTEX2`` (as
``VERTEX_SE2``) and ``EDGE2 i j dx dy dtheta Ixx Ixy Iyy Itt Ixt Iyt`` (note the order) are
read too; files are always written as g2o. Other line types (landmarks, 3D) are
an error naming the line, or skipped with a :class:`G2oWarning` when ``ignore_unknown``.

A file with edges but no ``VERTEX_SE2`` lines gets an initial guess composed from the
edges: a breadth-first walk from the smallest id that prefers odometry edges
(``j = i ± 1``), the first vertex at the origin.

Cost (χ²): ``chi2_gtsam = 2 × NonlinearFactorGraph.error`` over the edge factors — GTSAM's
error is ``½ Σ ‖Log(z⁻¹ x_i⁻¹ x_j)‖²_Ω`` with the Pose2 logarithm as local coordinates —
and ``chi2_g2o = Σ eᵀ Ω e`` with g2o's ``e = (x, y, θ)`` of ``z⁻¹ x_i⁻¹ x_j`` (what the
``g2o`` tool prints). The two agree to first order near the optimum and exactly when every
residual is a pure translation along x or the headings are zero. The prior that holds the
gauge is never counted. With a robust kernel, ``robust_cost`` is ``2 × error`` of the robust
graph as optimised; the χ² values stay the plain quadratic ones.
"""

from __future__ import annotations

import io
import math
import os
import time
import warnings
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pulslam.atomic import write_json, write_text
from pulslam.errors import DataFormatError, InvalidArgumentError, SlamError
from pulslam.types import FloatArray, wrap_angle

IntArray = NDArray[np.int64]

SUPPORTED_TYPES = ("VERTEX_SE2", "EDGE_SE2", "FIX", "VERTEX2", "EDGE2")
METHODS = ("lm", "isam2")
ROBUST_KERNELS = ("huber", "cauchy")
DEFAULT_ROBUST_K = {"huber": 1.345, "cauchy": 2.3849}
"""95 %-efficiency tuning constants of the Huber and Cauchy M-estimators (on whitened residuals)."""

_UPPER = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))
"""g2o's order of the upper triangle of a 3×3 information matrix (row-major)."""

_TORO = ((0, 0), (0, 1), (1, 1), (2, 2), (0, 2), (1, 2))
"""TORO's (``EDGE2``) order of the same entries: xx xy yy tt xt yt."""

GAUGE_SIGMA = 1e-6
"""Standard deviation (m, rad) of the prior that holds the gauge vertices."""


class G2oWarning(UserWarning):
    """Lines of a g2o file were skipped (``ignore_unknown``)."""


@dataclass(frozen=True)
class PoseGraph2D:
    """A planar pose graph as stored in a g2o file.

    Attributes:
        ids: ``(N,) int64`` vertex ids, strictly increasing.
        poses: ``(N, 3) float64`` vertex poses ``(x, y, theta)`` in the world frame, row ``k``
            for ``ids[k]`` (the file's initial guess, or the odometry-composed one).
        edges: ``(M, 2) int64`` vertex ids ``(i, j)`` of each edge, in file order.
        measurements: ``(M, 3) float64`` pose of ``j`` in the frame of ``i``.
        information: ``(M, 3, 3) float64`` symmetric positive definite information matrices
            over ``(x, y, theta)``.
        fixed: ids held fixed (``FIX`` lines); empty = hold the smallest id.
        composed_initial_guess: ``True`` when ``poses`` was composed from the edges because
            the file had no vertex lines.
        skipped: ``(line number, type)`` of every line skipped as unknown.
    """

    ids: IntArray
    poses: FloatArray
    edges: IntArray
    measurements: FloatArray
    information: FloatArray
    fixed: tuple[int, ...] = ()
    composed_initial_guess: bool = False
    skipped: tuple[tuple[int, str], ...] = field(default_factory=tuple)

    @property
    def n_vertices(self) -> int:
        """Number of vertices."""
        return int(self.ids.shape[0])

    @property
    def n_edges(self) -> int:
        """Number of edges."""
        return int(self.edges.shape[0])

    def index_of(self, ids: IntArray) -> IntArray:
        """Row indices in :attr:`poses` of vertex ``ids`` (``(K,) int64``)."""
        return np.searchsorted(self.ids, np.asarray(ids, dtype=np.int64))

    def with_poses(self, poses: FloatArray) -> PoseGraph2D:
        """A copy with new vertex poses ``(N, 3)`` (e.g. the optimised ones)."""
        poses = np.asarray(poses, dtype=np.float64)
        if poses.shape != self.poses.shape:
            raise InvalidArgumentError(f"poses must have shape {self.poses.shape}, "
                                       f"got {poses.shape}")
        return PoseGraph2D(self.ids, poses.copy(), self.edges, self.measurements,
                           self.information, self.fixed, False, self.skipped)

    @staticmethod
    def from_arrays(
        poses: FloatArray,
        edges: IntArray | list[tuple[int, int]],
        measurements: FloatArray,
        information: FloatArray,
        *,
        ids: IntArray | None = None,
        fixed: tuple[int, ...] = (),
    ) -> PoseGraph2D:
        """Build and validate a graph from arrays.

        Args:
            poses: ``(N, 3)`` vertex poses (world frame).
            edges: ``(M, 2)`` vertex ids ``(i, j)``.
            measurements: ``(M, 3)`` pose of ``j`` in the frame of ``i``.
            information: ``(M, 3, 3)`` or ``(3, 3)`` (shared by all edges) information.
            ids: ``(N,)`` vertex ids; default ``0 … N−1``.
            fixed: ids held fixed.
        """
        poses = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
        n = poses.shape[0]
        ids_arr = np.arange(n, dtype=np.int64) if ids is None else np.asarray(ids, np.int64)
        e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
        z = np.asarray(measurements, dtype=np.float64).reshape(-1, 3)
        info = np.asarray(information, dtype=np.float64)
        if info.shape == (3, 3):
            info = np.broadcast_to(info, (e.shape[0], 3, 3)).copy()
        if ids_arr.shape != (n,) or np.any(np.diff(ids_arr) <= 0):
            raise InvalidArgumentError("ids must be (N,) strictly increasing")
        if z.shape[0] != e.shape[0] or info.shape != (e.shape[0], 3, 3):
            raise InvalidArgumentError(
                f"{e.shape[0]} edges need {e.shape[0]} measurements (got {z.shape[0]}) and "
                f"information (M, 3, 3) (got {info.shape})"
            )
        known = set(ids_arr.tolist())
        for i, j in e.tolist():
            if i not in known or j not in known:
                raise InvalidArgumentError(f"edge ({i}, {j}) names a vertex that is not given")
        return PoseGraph2D(ids_arr, poses.copy(), e, z.copy(), info, tuple(fixed))


# --------------------------------------------------------------------------- reading


def _floats(parts: list[str], path: Path, lineno: int) -> list[float]:
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise DataFormatError(f"{path}:{lineno}: not a number in {' '.join(parts)!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise DataFormatError(f"{path}:{lineno}: non-finite value in {' '.join(parts)!r}")
    return values


def _vertex_id(text: str, path: Path, lineno: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise DataFormatError(f"{path}:{lineno}: vertex id {text!r} is not an integer") from None
    if value < 0:
        raise DataFormatError(f"{path}:{lineno}: vertex id {value} is negative")
    return value


def information_from_upper(values: FloatArray, *, toro: bool = False) -> FloatArray:
    """``(3, 3)`` symmetric matrix from g2o's 6 upper-triangular values (row-major).

    ``toro=True`` reads TORO's ``EDGE2`` order (xx xy yy tt xt yt) instead.
    """
    info = np.zeros((3, 3), dtype=np.float64)
    for (r, c), v in zip(_TORO if toro else _UPPER, values, strict=True):
        info[r, c] = info[c, r] = v
    return info


def information_to_upper(info: FloatArray) -> FloatArray:
    """g2o's 6 upper-triangular values ``(I11 I12 I13 I22 I23 I33)`` of a 3×3 matrix."""
    return np.array([info[r, c] for r, c in _UPPER], dtype=np.float64)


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
                values = _floats(parts[3:12], path, lineno)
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


# --------------------------------------------------------------------------- writing


def format_g2o(graph: PoseGraph2D) -> str:
    """The g2o text of ``graph`` (vertices, FIX, edges), numbers with 17 significant digits."""

    def num(v: float) -> str:
        return format(float(v), ".17g")

    lines = []
    for vid, p in zip(graph.ids.tolist(), graph.poses, strict=True):
        lines.append(f"VERTEX_SE2 {vid} {num(p[0])} {num(p[1])} {num(p[2])}")
    if graph.fixed:
        lines.append("FIX " + " ".join(str(v) for v in graph.fixed))
    for (i, j), z, info in zip(graph.edges.tolist(), graph.measurements, graph.information,
                               strict=True):
        upper = " ".join(num(v) for v in information_to_upper(info))
        lines.append(f"EDGE_SE2 {i} {j} {num(z[0])} {num(z[1])} {num(z[2])} {upper}")
    return "\n".join(lines) + "\n"


def write_g2o(path: str | os.PathLike[str], graph: PoseGraph2D) -> Path:
    """Atomically write ``graph`` as a g2o file and return its path."""
    write_text(path, format_g2o(graph))
    return Path(path)


def write_g2o_arrays(
    path: str | os.PathLike[str],
    poses: FloatArray,
    edges: IntArray | list[tuple[int, int]],
    measurements: FloatArray,
    information: FloatArray,
) -> Path:
    """Write a g2o file from plain arrays (see :meth:`PoseGraph2D.from_arrays`)."""
    return write_g2o(path, PoseGraph2D.from_arrays(poses, edges, measurements, information))


# --------------------------------------------------------------------------- cost


def edge_residuals(graph: PoseGraph2D, poses: FloatArray | None = None) -> FloatArray:
    """``(M, 3)`` g2o residuals ``e = t2v(z⁻¹ (x_i⁻¹ x_j))`` at ``poses`` (default: the graph's)."""
    p = graph.poses if poses is None else np.asarray(poses, dtype=np.float64)
    a = p[graph.index_of(graph.edges[:, 0])]
    b = p[graph.index_of(graph.edges[:, 1])]
    z = graph.measurements
    # x_i⁻¹ x_j
    ca, sa = np.cos(a[:, 2]), np.sin(a[:, 2])
    dx, dy = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
    rel = np.column_stack((ca * dx + sa * dy, -sa * dx + ca * dy, b[:, 2] - a[:, 2]))
    # z⁻¹ rel
    cz, sz = np.cos(z[:, 2]), np.sin(z[:, 2])
    ex, ey = rel[:, 0] - z[:, 0], rel[:, 1] - z[:, 1]
    return np.column_stack(
        (cz * ex + sz * ey, -sz * ex + cz * ey, wrap_angle(rel[:, 2] - z[:, 2]))
    )


def chi2_g2o(graph: PoseGraph2D, poses: FloatArray | None = None) -> float:
    """g2o's χ² ``Σ eᵀ Ω e`` over the edges at ``poses`` (default: the graph's)."""
    e = edge_residuals(graph, poses)
    return float(np.einsum("mi,mij,mj->", e, graph.information, e))


# --------------------------------------------------------------------------- GTSAM


@dataclass(frozen=True)
class OptimizationResult:
    """Outcome of :func:`optimize_graph`.

    Attributes:
        poses: ``(N, 3)`` optimised poses, rows as ``graph.ids``.
        initial_chi2 / final_chi2: ``2 × error`` of the plain (non-robust) edge factors.
        initial_chi2_g2o / final_chi2_g2o: g2o's χ² (see the module docstring).
        initial_robust_cost / final_robust_cost: ``2 × error`` of the graph as optimised
            (equal to the χ² without a robust kernel).
        iterations: LM iterations, or iSAM2 updates (one per vertex plus relinearisation).
        time_s: wall-clock seconds spent building and optimising.
    """

    poses: FloatArray
    initial_chi2: float
    final_chi2: float
    initial_chi2_g2o: float
    final_chi2_g2o: float
    initial_robust_cost: float
    final_robust_cost: float
    iterations: int
    time_s: float


def _noise_model(info: FloatArray, robust: str | None, robust_k: float | None) -> Any:
    import gtsam

    gaussian = gtsam.noiseModel.Gaussian.Information(info)
    if robust is None:
        return gaussian
    k = DEFAULT_ROBUST_K[robust] if robust_k is None else robust_k
    kernel = (gtsam.noiseModel.mEstimator.Huber.Create(k) if robust == "huber"
              else gtsam.noiseModel.mEstimator.Cauchy.Create(k))
    return gtsam.noiseModel.Robust.Create(kernel, gaussian)


def _edge_factors(graph: PoseGraph2D, robust: str | None, robust_k: float | None) -> list[Any]:
    import gtsam

    factors = []
    for (i, j), z, info in zip(graph.edges.tolist(), graph.measurements, graph.information,
                               strict=True):
        factors.append(gtsam.BetweenFactorPose2(
            int(i), int(j), gtsam.Pose2(float(z[0]), float(z[1]), float(z[2])),
            _noise_model(info, robust, robust_k)))
    return factors


def _values(ids: IntArray, poses: FloatArray) -> Any:
    import gtsam

    values = gtsam.Values()
    for vid, p in zip(ids.tolist(), poses, strict=True):
        values.insert(int(vid), gtsam.Pose2(float(p[0]), float(p[1]), float(p[2])))
    return values


def _poses_of(values: Any, ids: IntArray) -> FloatArray:
    out = np.empty((ids.shape[0], 3), dtype=np.float64)
    for k, vid in enumerate(ids.tolist()):
        pose = values.atPose2(int(vid))
        out[k] = (pose.x(), pose.y(), pose.theta())
    return out


def _gauge_priors(graph: PoseGraph2D, poses: FloatArray) -> list[Any]:
    import gtsam

    noise = gtsam.noiseModel.Isotropic.Sigma(3, GAUGE_SIGMA)
    fixed = graph.fixed or (int(graph.ids[0]),)
    idx = graph.index_of(np.asarray(fixed, dtype=np.int64))
    return [gtsam.PriorFactorPose2(int(v), gtsam.Pose2(*map(float, poses[k])), noise)
            for v, k in zip(fixed, idx.tolist(), strict=True)]


def _check_connected(graph: PoseGraph2D) -> None:
    # Reuse the breadth-first walk: it raises when a vertex is unreachable.
    if graph.n_vertices > 1:
        compose_initial_guess(graph.ids, graph.edges, graph.measurements)


def chi2_gtsam(graph: PoseGraph2D, poses: FloatArray) -> float:
    """``2 × error`` of the plain GTSAM edge factors of ``graph`` at ``poses``."""
    import gtsam

    factor_graph = gtsam.NonlinearFactorGraph()
    for f in _edge_factors(graph, None, None):
        factor_graph.add(f)
    return 2.0 * float(factor_graph.error(_values(graph.ids, poses)))


def optimize_graph(
    graph: PoseGraph2D,
    *,
    method: str = "lm",
    robust: str | None = None,
    robust_k: float | None = None,
    max_iterations: int = 100,
    relative_tolerance: float = 1e-10,
    relinearize_threshold: float = 0.01,
    relinearize_skip: int = 10,
) -> OptimizationResult:
    """Optimise ``graph`` with GTSAM from its vertex poses.

    Args:
        graph: the pose graph; its ``poses`` are the initial guess.
        method: ``"lm"`` (batch Levenberg–Marquardt) or ``"isam2"`` (vertices added one at a
            time in id order, each initialised by composing the current estimate of a
            neighbour with the edge measurement; then relinearising updates until the cost
            stops falling).
        robust: ``None``, ``"huber"`` or ``"cauchy"`` M-estimator on every edge.
        robust_k: kernel width on whitened residuals (default :data:`DEFAULT_ROBUST_K`).
        max_iterations: LM iterations, or extra iSAM2 relinearisation updates.
        relative_tolerance: stop when the cost falls by less than this fraction.
        relinearize_threshold: iSAM2 relinearises a variable whose update exceeds this
            (GTSAM's default is 0.1; with 0.01 the final χ² is within 2e-7 (3,500 poses)
            to 2e-4 (1,500 poses) of LM's on the Manhattan benchmark).
        relinearize_skip: iSAM2 checks for relinearisation every this many updates during
            the incremental pass (GTSAM's default 10); the final passes force it.

    Raises:
        InvalidArgumentError: unknown ``method`` or ``robust``.
        DataFormatError: the graph is not connected (its gauge would be undetermined).
        SlamError: GTSAM failed (e.g. an indeterminate linear system).
    """
    import gtsam

    if method not in METHODS:
        raise InvalidArgumentError(f"method {method!r}: expected one of {', '.join(METHODS)}")
    if robust is not None and robust not in ROBUST_KERNELS:
        raise InvalidArgumentError(
            f"robust {robust!r}: expected one of {', '.join(ROBUST_KERNELS)} or none"
        )
    if robust_k is not None and not robust_k > 0:
        raise InvalidArgumentError(f"robust_k {robust_k!r}: must be > 0")
    _check_connected(graph)
    start = time.perf_counter()
    factors = _edge_factors(graph, robust, robust_k)
    priors = _gauge_priors(graph, graph.poses)
    full = gtsam.NonlinearFactorGraph()
    for f in factors:
        full.add(f)
    initial = _values(graph.ids, graph.poses)
    initial_robust = 2.0 * float(full.error(initial))
    for f in priors:
        full.add(f)
    try:
        if method == "lm":
            params = gtsam.LevenbergMarquardtParams()
            params.setMaxIterations(max_iterations)
            params.setRelativeErrorTol(relative_tolerance)
            params.setAbsoluteErrorTol(0.0)
            optimizer = gtsam.LevenbergMarquardtOptimizer(full, initial, params)
            result = optimizer.optimize()
            iterations = int(optimizer.iterations())
        else:
            result, iterations = _run_isam2(graph, factors, priors, max_iterations,
                                            relative_tolerance, relinearize_threshold,
                                            relinearize_skip)
    except RuntimeError as err:
        raise SlamError(f"GTSAM {method} failed: {err}") from None
    elapsed = time.perf_counter() - start
    poses = _poses_of(result, graph.ids)
    robust_graph = gtsam.NonlinearFactorGraph()
    for f in factors:
        robust_graph.add(f)
    return OptimizationResult(
        poses=poses,
        initial_chi2=chi2_gtsam(graph, graph.poses),
        final_chi2=chi2_gtsam(graph, poses),
        initial_chi2_g2o=chi2_g2o(graph),
        final_chi2_g2o=chi2_g2o(graph, poses),
        initial_robust_cost=initial_robust,
        final_robust_cost=2.0 * float(robust_graph.error(result)),
        iterations=iterations,
        time_s=elapsed,
    )


def _run_isam2(
    graph: PoseGraph2D,
    factors: list[Any],
    priors: list[Any],
    max_updates: int,
    relative_tolerance: float,
    relinearize_threshold: float,
    relinearize_skip: int,
) -> tuple[Any, int]:
    """Incremental iSAM2 over the vertices in id order; returns (values, updates)."""
    import gtsam

    from pulslam.types import between, compose

    params = gtsam.ISAM2Params()
    params.setRelinearizeThreshold(relinearize_threshold)
    params.relinearizeSkip = relinearize_skip
    isam = gtsam.ISAM2(params)
    index = {int(v): k for k, v in enumerate(graph.ids)}
    # Each edge is added with the later (in id order) of its two vertices.
    by_vertex: list[list[int]] = [[] for _ in graph.ids]
    for m, (i, j) in enumerate(graph.edges.tolist()):
        by_vertex[max(index[i], index[j])].append(m)
    for edge_list in by_vertex:  # odometry edges (|i - j| = 1) first
        edge_list.sort(key=lambda m: abs(int(graph.edges[m, 1] - graph.edges[m, 0])) != 1)
    prior_at = {index[int(p.keys()[0])]: p for p in priors}
    origin = np.zeros(3, dtype=np.float64)
    updates = 0
    pending_factors = gtsam.NonlinearFactorGraph()
    pending_values = gtsam.Values()
    pending_keys: list[int] = []
    pending_edges: list[tuple[int, int]] = []
    anchored_keys: set[int] = set()  # in iSAM2 already, or holding a gauge prior
    fresh: dict[int, FloatArray] = {}
    for k, vid in enumerate(graph.ids.tolist()):
        guess = graph.poses[k]
        for m in by_vertex[k]:
            i, j = (int(v) for v in graph.edges[m])
            other = index[i] if index[j] == k else index[j]
            if other != k:
                other_id = int(graph.ids[other])
                if pending_values.exists(other_id):
                    known = np.array(_pose_tuple(pending_values.atPose2(other_id)))
                elif other_id in fresh:
                    known = fresh[other_id]
                else:
                    known = np.array(_pose_tuple(isam.calculateEstimatePose2(other_id)))
                z = graph.measurements[m]
                guess = (compose(known, z) if index[j] == k
                         else compose(known, between(z, origin)))
                break
        for m in by_vertex[k]:
            pending_factors.add(factors[m])
            pending_edges.append((int(graph.edges[m, 0]), int(graph.edges[m, 1])))
        if k in prior_at:
            pending_factors.add(prior_at[k])
            anchored_keys.add(int(vid))
        pending_values.insert(int(vid), gtsam.Pose2(*map(float, guess)))
        pending_keys.append(int(vid))
        # New vertices wait until each is tied to the anchored graph (an update with a
        # variable that is not would be an indeterminate system): e.g. a vertex whose edges
        # all lead to later vertices, or everything before the FIX vertex.
        if _all_anchored(pending_keys, pending_edges, anchored_keys):
            isam.update(pending_factors, pending_values)
            updates += 1
            anchored_keys.update(pending_keys)
            # One new vertex hung off the graph by one edge leaves the estimates of the
            # others unchanged and sits at its guess; the guess then serves as its estimate
            # for the next vertex (saves a back-substitution).
            leaf = len(pending_keys) == 1 and pending_factors.size() == 1
            fresh = ({pending_keys[0]: np.array(_pose_tuple(pending_values.atPose2(
                pending_keys[0])))} if leaf else {})
            pending_factors = gtsam.NonlinearFactorGraph()
            pending_values = gtsam.Values()
            pending_keys = []
            pending_edges = []
    result = isam.calculateEstimate()
    cost = float(isam.getFactorsUnsafe().error(result))
    for _ in range(max_updates):
        isam.update(force_relinearize=True)
        updates += 1
        result = isam.calculateEstimate()
        new_cost = float(isam.getFactorsUnsafe().error(result))
        if cost - new_cost <= relative_tolerance * max(cost, 1e-300):
            cost = new_cost
            break
        cost = new_cost
    return result, updates


def _all_anchored(keys: list[int], edges: list[tuple[int, int]], anchored: set[int]) -> bool:
    """Whether every key in ``keys`` is joined by ``edges`` to a key in ``anchored``."""
    parent: dict[int, int] = {}

    def find(a: int) -> int:
        parent.setdefault(a, a)
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    anchor = -1  # g2o ids are ≥ 0
    for i, j in edges:
        for v in (i, j):
            if v in anchored:
                parent[find(v)] = find(anchor)
        parent[find(i)] = find(j)
    for v in keys:
        if v in anchored:
            parent[find(v)] = find(anchor)
    root = find(anchor)
    return all(find(v) == root for v in keys)


def _pose_tuple(pose: Any) -> tuple[float, float, float]:
    return (pose.x(), pose.y(), pose.theta())


# --------------------------------------------------------------------------- file → results


def optimize_g2o_file(
    path: Path,
    out: Path,
    *,
    method: str = "lm",
    robust: str | None = None,
    ignore_unknown: bool = False,
    robust_k: float | None = None,
) -> dict[str, Any]:
    """``pulslam slam --g2o``: optimise a g2o file and write the results to ``out``.

    Writes ``optimized.g2o`` (same edges, optimised vertices), ``summary.json`` and
    ``trajectory.png`` (vertices and edges before and after). Returns the summary: counts,
    ``initial_chi2`` / ``final_chi2`` (``2 × GTSAM error``), the g2o-convention χ², robust
    cost, iterations, optimisation time in seconds, and the method and kernel used.
    """
    from pulslam.plots.pose_graphs import plot_pose_graph_before_after

    graph = read_g2o(path, ignore_unknown=ignore_unknown)
    result = optimize_graph(graph, method=method, robust=robust, robust_k=robust_k)
    optimized = graph.with_poses(result.poses)
    out = Path(out)
    write_g2o(out / "optimized.g2o", optimized)
    summary: dict[str, Any] = {
        "input": str(path),
        "method": method,
        "robust": robust or "none",
        "robust_k": (DEFAULT_ROBUST_K[robust] if robust_k is None else robust_k)
        if robust else None,
        "vertices": graph.n_vertices,
        "edges": graph.n_edges,
        "loop_closures": int(np.sum(np.abs(graph.edges[:, 1] - graph.edges[:, 0]) != 1)),
        "composed_initial_guess": graph.composed_initial_guess,
        "skipped_lines": len(graph.skipped),
        "initial_chi2": result.initial_chi2,
        "final_chi2": result.final_chi2,
        "initial_chi2_g2o": result.initial_chi2_g2o,
        "final_chi2_g2o": result.final_chi2_g2o,
        "initial_robust_cost": result.initial_robust_cost,
        "final_robust_cost": result.final_robust_cost,
        "iterations": result.iterations,
        "time_s": result.time_s,
        "chi2_definition": "2 x GTSAM NonlinearFactorGraph.error over the edges "
                           "(gauge prior excluded); *_g2o: sum e^T Omega e, g2o's e",
    }
    plot_pose_graph_before_after(graph.poses, result.poses, graph.index_of(graph.edges),
                                 out / "trajectory.png",
                                 title=f"{Path(path).name}: {method}"
                                       f"{'' if robust is None else ' + ' + robust}")
    summary["files"] = ["optimized.g2o", "summary.json", "trajectory.png"]
    write_json(out / "summary.json", summary)
    return summary

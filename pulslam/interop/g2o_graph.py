"""g2o planar pose graphs: the in-memory graph, the format's constants and information
matrices (see :mod:`pulslam.interop.g2o` for the format)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from pulslam.errors import InvalidArgumentError
from pulslam.types import FloatArray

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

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

The implementation is split by job: :mod:`~pulslam.interop.g2o_graph` (the graph),
:mod:`~pulslam.interop.g2o_read`, :mod:`~pulslam.interop.g2o_write` and
:mod:`~pulslam.interop.g2o_optimize` (cost, GTSAM, ``slam --g2o``).
"""

from __future__ import annotations

from pulslam.interop.g2o_graph import (
    DEFAULT_ROBUST_K,
    GAUGE_SIGMA,
    METHODS,
    ROBUST_KERNELS,
    SUPPORTED_TYPES,
    G2oWarning,
    IntArray,
    PoseGraph2D,
    information_from_upper,
    information_to_upper,
)
from pulslam.interop.g2o_optimize import (
    OptimizationResult,
    chi2_g2o,
    chi2_gtsam,
    edge_residuals,
    optimize_g2o_file,
    optimize_graph,
)
from pulslam.interop.g2o_read import (
    MAX_G2O_INFORMATION,
    MAX_G2O_VALUE,
    MAX_VERTEX_ID,
    compose_initial_guess,
    read_g2o,
)
from pulslam.interop.g2o_write import format_g2o, write_g2o, write_g2o_arrays

__all__ = [
    "DEFAULT_ROBUST_K",
    "GAUGE_SIGMA",
    "MAX_G2O_INFORMATION",
    "MAX_G2O_VALUE",
    "MAX_VERTEX_ID",
    "METHODS",
    "ROBUST_KERNELS",
    "SUPPORTED_TYPES",
    "G2oWarning",
    "IntArray",
    "OptimizationResult",
    "PoseGraph2D",
    "chi2_g2o",
    "chi2_gtsam",
    "compose_initial_guess",
    "edge_residuals",
    "format_g2o",
    "information_from_upper",
    "information_to_upper",
    "optimize_g2o_file",
    "optimize_graph",
    "read_g2o",
    "write_g2o",
    "write_g2o_arrays",
]

"""Loop-closure search over a window that grows with the distance travelled (not the gate).

The Mahalanobis gate of :mod:`pulslam.slam.loop_closure` finds revisits only when the
marginal covariance covers the drift. After a long loop it often does not, and ICP started
from a prediction metres off does not converge. This search, like Karto / SLAM Toolbox and
Cartographer, does not rely on the covariance (it may only widen the window):

1. **When**: at every ``window_every``-th keyframe once ``window_min_travel`` metres have
   been driven since the last accepted closure (of any kind).
2. **Where**: the older keyframe (≥ ``min_separation`` keyframes back) nearest to the
   current estimate within ``w + search_radius``, with the window half-width
   ``w = window_base + window_drift · s`` and heading half-width
   ``min(window_theta_base + window_theta_drift · s, window_theta_max)``, where ``s`` is the
   shortest travel from that keyframe to the current one through the graph (odometry links
   weigh the distance driven, closures nothing): the drift between two poses is bounded by
   what was driven between them. The graph's marginals can only widen it: both half-widths
   are at least ``window_sigmas`` × the sum of the two keyframes' std (x-y capped at
   ``window_max``), as the drift grows faster than ``window_drift`` where a turn was matched
   poorly. A keyframe whose travel window would exceed ``window_max`` is not
   searched: the true match may lie outside any window affordable, and a long corridor's
   repeating doors inside it would be accepted instead.
3. **Match**: correlative search (:mod:`pulslam.slam.correlative`) of the current scan
   against that keyframe's scan and ``window_map_keyframes`` neighbours on each side, over the
   window around the predicted relative pose; a score ≥ ``window_min_score`` is refined by
   ICP and verified like any closure (fitness, RMSE, ICP within ``max_correction`` of the
   correlative pose).
4. **Confirm**: a single match is never trusted (corridors repeat). It waits up to
   ``window_confirm_keyframes`` keyframes (searching at every loop-closure keyframe
   meanwhile) for a second verified window match, from another keyframe, whose implied
   correction of the drift (a rigid transform of the estimate) agrees within
   ``window_confirm_distance`` / ``window_confirm_rotation``; then both enter the graph.
   Their factors are Gaussian: the residual of a true closure after a long drift is many
   match σ, which a robust kernel would treat as an outlier and ignore.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from pulslam.slam.config import LoopClosureConfig
from pulslam.slam.correlative import CorrelativeResult, correlative_match
from pulslam.slam.line_target import rotate_vectors
from pulslam.slam.uncertainty import heading_std, position_std
from pulslam.types import FloatArray, Pose, between, compose

EDGE_CELL = 0.2
"""A correlative best within this of its window's border lies on the border, m (the coarse
raster's cell)."""


@dataclass(frozen=True)
class WindowClosure:
    """A verified window-search match.

    Attributes:
        keyframe: the current keyframe ``j``.
        candidate: the older keyframe ``i`` it was matched to.
        delta: ``(3,)`` pose of ``j`` in ``i``'s frame (the closure's measurement).
        covariance: ``(3, 3)`` its covariance (local frame).
        correction: ``(3,)`` world transform ``C`` with ``C ⊕ est_j = est_i ⊕ delta``: the
            rigid correction of the drift the closure implies.
        score: correlative score.
        axis: ``(2,)`` unit vector in the world frame (as the candidate's estimate turns it)
            along which an axial match (:func:`ambiguity_verdict`) leaves the place open;
            ``None`` for a unique match.
    """

    keyframe: int
    candidate: int
    delta: Pose
    covariance: FloatArray
    correction: Pose
    score: float
    axis: FloatArray | None = None


AmbiguityVerdict = Literal["unique", "axial", "ambiguous"]


def ambiguity_verdict(found: CorrelativeResult, limit: float, axial: bool) -> AmbiguityVerdict:
    """Whether a correlative match is ``"unique"`` (``ambiguity ≤ limit``), ``"axial"`` or not.

    ``"axial"``: a rival scores above ``limit`` of the best, but every such rival lies on the
    line through the best pose along ``found.axis`` (``lateral_ambiguity ≤ limit``) — a
    corridor, where the match fixes the heading and the offset across the line and the
    closure enters with its covariance widened along it (``axial`` must allow that).
    """
    if found.ambiguity <= limit:
        return "unique"
    if axial and found.axis is not None and found.lateral_ambiguity <= limit:
        return "axial"
    return "ambiguous"


def widen_along_axis(covariance: FloatArray, axis_target: FloatArray, extent: float,
                     delta: Pose) -> tuple[FloatArray, FloatArray]:
    """A closure's covariance widened by ``extent²`` along its axis; and that axis.

    ``axis_target`` is the axis in the candidate's (target) frame; the covariance of a
    ``delta`` (pose of the keyframe in the candidate's frame, right perturbation) lives in the
    keyframe's frame, where the axis is ``R(θ_delta)ᵀ axis_target``.
    """
    u = rotate_vectors(-float(delta[2]), axis_target)[0]
    out = np.array(covariance, dtype=np.float64, copy=True)
    out[:2, :2] += extent**2 * np.outer(u, u)
    return out, u


def graph_travel(links: list[tuple[int, int, float]], j: int) -> FloatArray:
    """``(j+1,)`` shortest travel (m) from each keyframe ``0 … j`` to ``j`` through the graph.

    ``links``: ``(a, b, metres)`` edges (links beyond ``j`` are ignored); odometry links weigh
    the distance driven, closures nothing. Unconnected keyframes are ``inf`` away.
    """
    n = j + 1
    kept = [(a, b, w) for a, b, w in links if a < n and b < n]
    if not kept:
        return np.full(n, np.inf)
    a, b, w = (np.array(v) for v in zip(*kept, strict=True))
    # Zero-weight links would vanish from a sparse matrix: a tiny positive weight keeps them.
    w = np.maximum(w.astype(np.float64), 1e-9)
    graph = csr_matrix((w, (a.astype(np.int64), b.astype(np.int64))), shape=(n, n))
    return np.asarray(dijkstra(graph, directed=False, indices=j), dtype=np.float64)


def _inverse(p: Pose) -> Pose:
    c, s = math.cos(p[2]), math.sin(p[2])
    return np.array([-c * p[0] - s * p[1], s * p[0] - c * p[1], -p[2]])


def implied_correction(candidate_pose: Pose, current_pose: Pose, delta: Pose) -> Pose:
    """``C`` with ``C ⊕ current_pose = candidate_pose ⊕ delta`` (world frame)."""
    return compose(compose(candidate_pose, delta), _inverse(current_pose))


class WindowSearch:
    """State of the window search: travel since the last closure, a match awaiting its pair.

    Args:
        config: the loop-closure settings (``window_*`` fields).
    """

    def __init__(self, config: LoopClosureConfig) -> None:
        self.config = config
        self.travelled = 0.0
        self.pending: WindowClosure | None = None
        self._last_search = -(10**9)

    def add_travel(self, distance: float) -> None:
        """The robot moved ``distance`` m (between keyframes)."""
        self.travelled += distance

    def closed(self) -> None:
        """A closure was accepted: the drift is corrected, the window shrinks again."""
        self.travelled = 0.0
        self.pending = None

    def by_travel(self) -> bool:
        """Whether ``window_min_travel`` metres have been driven since the last closure."""
        return self.travelled >= self.config.window_min_travel

    def failed_gate_far(self, travels: list[float]) -> bool:
        """Whether failed gated candidates this far through the graph (m) count as a revisit.

        A candidate ``window_failed_gate_travel`` m or more away may have drifted beyond what
        ICP from the estimate corrects; a nearer one bounds the drift, so its failed
        verification is a poor view, and a wide search there would find aliases.
        """
        least = self.config.window_failed_gate_travel
        return bool(travels) and (least <= 0.0 or max(travels) >= least)

    def due(self, j: int, revisit: bool = False) -> bool:
        """Whether keyframe ``j`` searches.

        ``revisit``: the gated search had candidates here and verified none; with
        ``window_after_failed_gate`` the search is then due whatever the travel since the last
        closure (a closure to a recent keyframe does not bound the drift to older ones).
        """
        cfg = self.config
        if not cfg.window_search:
            return False
        if not self.by_travel() and not (revisit and cfg.window_after_failed_gate):
            return False
        if self.pending is not None and j - self.pending.keyframe > cfg.window_confirm_keyframes:
            self.pending = None
        if self.pending is None and j - self._last_search < cfg.window_every:
            return False  # a pending match searches at once for its confirmation
        self._last_search = j
        return True

    def window(self, travel: float, scale: float = 1.0,
               floor: tuple[float, float] = (0.0, 0.0)) -> tuple[float, float]:
        """``(half-width m, heading half-width rad)`` for a candidate ``travel`` m away.

        ``floor``: the least half-widths (the marginals' σ, :meth:`covariance_floor`); the
        translation floor is capped at ``window_max``. ``scale`` widens both (an expanded
        search), the translation up to ``window_max``, the heading up to ``window_theta_max``.
        """
        cfg = self.config
        w = max(cfg.window_base + cfg.window_drift * travel, min(floor[0], cfg.window_max))
        wt = max(cfg.window_theta_base + cfg.window_theta_drift * travel, floor[1])
        return (min(scale * w, max(w, cfg.window_max)), min(scale * wt, cfg.window_theta_max))

    def covariance_floor(self, candidate: FloatArray, current: FloatArray) -> tuple[float, float]:
        """Least window half-widths from the marginals of the candidate and current keyframe.

        ``window_sigmas`` × the sum of their std (x-y: the square root of each block's
        largest eigenvalue; heading: θ), which bounds the std of their relative pose whatever
        their correlation. The travel rule assumes the drift grows by ``window_drift`` per
        metre; where the graph knows it grew faster (a turn with a poor match on the way),
        the window follows it. ``(0, 0)`` when ``window_sigmas`` is 0.
        """
        k = self.config.window_sigmas
        if k <= 0.0:
            return (0.0, 0.0)
        return (k * (position_std(candidate) + position_std(current)),
                k * (heading_std(candidate) + heading_std(current)))

    def candidate(self, j: int, pose: Pose, poses: FloatArray, eligible: FloatArray,
                  travel: FloatArray) -> tuple[int, float] | None:
        """``(keyframe, travel m)`` of the nearest older keyframe within its window, or ``None``.

        ``travel``: ``(j+1,)`` shortest travel from each keyframe to ``j`` through the graph.
        """
        last = j - self.config.min_separation
        if last < 0:
            return None
        cfg = self.config
        d = np.hypot(poses[: last + 1, 0] - pose[0], poses[: last + 1, 1] - pose[1])
        w = cfg.window_base + cfg.window_drift * travel[: last + 1]
        ok = eligible[: last + 1] & (w <= cfg.window_max) & (d <= w + cfg.search_radius)
        d = np.where(ok, d, np.inf)
        k = int(np.argmin(d))
        return (k, float(travel[k])) if math.isfinite(d[k]) else None

    def match(self, points: FloatArray, target: FloatArray, predicted: Pose,
              travel: float, scale: float = 1.0,
              floor: tuple[float, float] = (0.0, 0.0)) -> CorrelativeResult:
        """Correlative search of ``points`` against ``target`` around ``predicted``."""
        w, wt = self.window(travel, scale, floor)
        return correlative_match(points, target, predicted, window_xy=w, window_theta=wt)

    def at_edge(self, found: CorrelativeResult, predicted: Pose, travel: float,
                scale: float = 1.0, floor: tuple[float, float] = (0.0, 0.0)) -> bool:
        """Whether ``found`` lies on the translation border of its window (one coarse cell)."""
        w, _ = self.window(travel, scale, floor)
        shift = between(predicted, found.pose)
        return bool(max(abs(shift[0]), abs(shift[1])) >= w - EDGE_CELL)

    def verdict(self, found: CorrelativeResult, predicted: Pose, extra: bool = False,
                axial: bool | None = None) -> AmbiguityVerdict:
        """``"unique"``, ``"axial"`` or ``"ambiguous"`` for a window match ``found``.

        A match that corrects the prediction by more than ``window_ambiguity_correction``
        while a rival elsewhere in the window scores above ``window_max_ambiguity`` of it is
        not identifiable: the rival may be the true place, nearer the prediction (a corridor
        seen from inside). An ``extra`` search (after a failed gated revisit, or expanded)
        also needs ``ambiguity ≤ window_extra_max_ambiguity`` whatever its correction.
        A match refused by those limits is ``"axial"`` when its rivals off its axis pass them
        (:func:`ambiguity_verdict`); ``axial`` (default ``axial_closures``) allows that.
        """
        cfg = self.config
        allow = cfg.axial_closures if axial is None else axial
        shift = between(predicted, found.pose)
        limits = []
        if math.hypot(shift[0], shift[1]) > cfg.window_ambiguity_correction:
            limits.append(cfg.window_max_ambiguity)
        if extra:
            limits.append(cfg.window_extra_max_ambiguity)
        return ambiguity_verdict(found, min(limits, default=1.0), allow)

    def confirm(self, closure: WindowClosure, current_pose: Pose) -> list[WindowClosure]:
        """Both closures if ``closure`` agrees with the pending one, else ``[]`` (it waits).

        The corrections are compared where they act: each moves ``current_pose`` (the
        estimate of ``closure.keyframe``); the two results must agree. Along the axis of an
        axial match they need not: it leaves the place along it open.
        """
        cfg = self.config
        pending = self.pending
        if pending is not None and pending.keyframe != closure.keyframe:
            moved_a = compose(pending.correction, current_pose)
            moved_b = compose(closure.correction, current_pose)
            diff = between(moved_a, moved_b)
            offset = np.array(moved_b[:2]) - np.array(moved_a[:2])  # world frame, as the axes
            for axis in (pending.axis, closure.axis):
                if axis is not None:
                    offset -= float(offset @ axis) * np.asarray(axis)
            if (math.hypot(offset[0], offset[1]) <= cfg.window_confirm_distance
                    and abs(diff[2]) <= cfg.window_confirm_rotation):
                self.pending = None
                return [pending, closure]
        self.pending = closure
        return []

"""Keyframes of the ``gtsam`` backend: their store, local maps, and keeping the map in step.

Each keyframe keeps its scan's points (for matching), the scan (for re-integrating the grid)
and its trajectory row. Poses live in growable arrays (``_kf_poses``, amortised O(1)
appends). After a loop closure the keyframe poses are copied from iSAM2 (all of them, or only
the recent ones after a small correction); trajectory rows move with their keyframes, lazily,
and the grid is re-integrated where moved keyframes' scans reach (``_reintegrate``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pulslam.slam.backends import GridBackend
from pulslam.slam.closure_consistency import ConsistencyPool
from pulslam.slam.line_target import LineTarget, clean_points, combine_targets
from pulslam.slam.loop_closure import LoopClosureDetector
from pulslam.slam.loop_search import WindowSearch
from pulslam.slam.matching import ScanMatcher
from pulslam.slam.place_recognition import PlaceIndex
from pulslam.slam.pose_graph import PoseGraph
from pulslam.types import FloatArray, Pose, Scan, between


@dataclass
class Keyframe:
    """One keyframe (its pose is in the backend's ``_kf_poses``)."""

    points: FloatArray | None  # (M, 2) float64 robot-frame points, None = no usable scan
    scan: Scan | None  # kept for re-integrating the grid
    row: int  # trajectory row of this keyframe
    target: LineTarget | None = None  # the matcher's prepared points, keyframe frame


class GtsamState(GridBackend):
    """The state the parts of :class:`~pulslam.slam.gtsam_backend.GtsamBackend` share.

    Declared here once (set in ``GtsamBackend._init_state``) so that each part — keyframes
    and map upkeep (:class:`KeyframeStore`), the graph (:mod:`pulslam.slam.gtsam_graph`),
    loop closures (:mod:`pulslam.slam.gtsam_closures`) — is typed against the same fields.
    """

    _matcher: ScanMatcher
    _detector: LoopClosureDetector
    _graph: PoseGraph
    _keyframes: list[Keyframe]
    _kf_poses: FloatArray  # (capacity, 3) keyframe pose estimates, world frame
    _kf_cov: FloatArray  # (3, 3) marginal covariance of the anchor keyframe (local frame)
    _rel: FloatArray  # (3,) motion since the anchor keyframe (its frame)
    _rel_cov: FloatArray  # (3, 3) its covariance
    _rel_unknown: FloatArray  # (3,) bool: axes of rel without information
    _row_kf: FloatArray  # (capacity,) int64 keyframe of each trajectory row
    _row_rel: FloatArray  # (capacity, 3) each row's offset from its keyframe
    _n_rows: int
    _loops: int
    _rejected: int
    _degraded_keyframes: int
    _has_scan: FloatArray  # (capacity,) bool
    _grid_poses: FloatArray  # (capacity, 3) pose each keyframe scan was last integrated at
    _links: list[tuple[int, int, float]]  # keyframe pairs joined in the graph, travel m
    _odometer: FloatArray  # (capacity,) distance driven when each keyframe was made, m
    _travel_cache: tuple[int, FloatArray] | None  # (j, travel of every keyframe to j)
    _last_full_refresh: int
    _stale: bool
    _row_move: tuple[int, FloatArray] | None
    _scan_reach: float
    _anchor: int
    _linked: set[tuple[int, int]]
    _base: int
    _lost: bool
    _restarts: int
    _window: WindowSearch
    _closure_log: list[dict[str, object]]
    _window_searches: int
    _recent_closures: list[float]
    _contradicted: list[float]
    _places: PlaceIndex
    _pool: ConsistencyPool

    # Implemented by the other parts (declared for the type checker).
    def _full_refresh(self) -> None:
        raise NotImplementedError

    def _restart_at(self, j: int) -> None:
        raise NotImplementedError

    def _lose_graph(self) -> None:
        raise NotImplementedError

    def _try_restart(self, scan: Scan, points: FloatArray | None) -> bool:
        raise NotImplementedError

    def _try_loop_closure(self, j: int, points: FloatArray) -> None:
        raise NotImplementedError


class KeyframeStore(GtsamState):
    """Keyframe bookkeeping, local maps, refreshes from iSAM2 and grid re-integration."""

    @property
    def n_keyframes(self) -> int:
        """Number of keyframes (nodes of the pose graph)."""
        return len(self._keyframes)

    def keyframe_poses(self) -> FloatArray:
        """``(K, 3)`` current keyframe pose estimates (world frame)."""
        if self._stale:
            self._full_refresh()
        return self._kf_poses[: len(self._keyframes)].copy()

    def keyframe_rows(self) -> FloatArray:
        """``(K,) int64`` trajectory row of each keyframe."""
        return np.array([kf.row for kf in self._keyframes], dtype=np.int64)

    def rebuild_map(self) -> None:
        """Re-integrate every keyframe scan at its current pose (the whole grid, O(map)).

        Offline runs that need the map only at the end turn re-integration after closures off
        (a huge ``pose_graph.reintegrate_threshold``) and call this once.
        """
        if self._stale:
            self._full_refresh()
        n = len(self._keyframes)
        ids = np.flatnonzero(self._has_scan[:n])
        if ids.size:
            self.rebuild_grid([self._keyframes[i].scan for i in ids],  # type: ignore[misc]
                              self._kf_poses[ids])
            self._grid_poses[:n] = self._kf_poses[:n]

    def _record_row(self, kf: int, rel: Pose) -> None:
        if self._n_rows == self._row_kf.shape[0]:
            n = 2 * self._n_rows
            self._row_kf = np.resize(self._row_kf, n)
            rel_grown = np.zeros((n, 3))
            rel_grown[: self._n_rows] = self._row_rel[: self._n_rows]
            self._row_rel = rel_grown
        self._row_kf[self._n_rows] = kf
        self._row_rel[self._n_rows] = rel
        self._n_rows += 1

    def _set_kf_pose(self, i: int, pose: Pose) -> None:
        if i >= self._kf_poses.shape[0]:
            grown = np.zeros((2 * self._kf_poses.shape[0], 3))
            grown[: self._kf_poses.shape[0]] = self._kf_poses
            self._kf_poses = grown
            self._has_scan = np.concatenate((self._has_scan, np.zeros_like(self._has_scan)))
            self._grid_poses = np.concatenate((self._grid_poses, np.zeros_like(self._grid_poses)))
            self._odometer = np.concatenate((self._odometer, np.zeros_like(self._odometer)))
        self._kf_poses[i] = pose

    def _mark_scan(self, j: int, scan: Scan) -> None:
        """Keyframe ``j`` keeps ``scan`` for matching and map re-integration."""
        self._has_scan[j] = True
        self._scan_reach = max(self._scan_reach, float(scan.range_max))

    def _scan_points(self, scan: Scan) -> FloatArray | None:
        try:
            pts = scan.points()
        except (ValueError, IndexError, TypeError):
            return None
        m = self.config.matcher
        pts = clean_points(pts, m.min_range, m.max_range)
        return pts if len(pts) >= m.min_points else None

    def _reference(self) -> int | None:
        """The keyframe to match against: the anchor, if it has a scan."""
        return self._anchor if self._keyframes[self._anchor].points is not None else None

    def _local_map(self, ref: int, count: int) -> LineTarget:
        """Up to ``count`` keyframe scans ending at ``ref``, combined in ``ref``'s frame."""
        parts = []
        ref_pose = self._kf_poses[ref]
        i = ref
        while i >= 0 and len(parts) < count:
            kf = self._keyframes[i]
            if kf.target is not None:
                parts.append((between(ref_pose, self._kf_poses[i]), kf.target))
            i -= 1
        return combine_targets(parts)

    def _candidate_map(self, c: int, m: int | None = None) -> LineTarget:
        """Scans of keyframes ``c−m … c+m`` (those with points) combined in ``c``'s frame.

        ``m`` defaults to ``loop_closure.map_keyframes``.
        """
        parts = []
        if m is None:
            m = self.config.loop_closure.map_keyframes
        for k in range(max(0, c - m), min(len(self._keyframes), c + m + 1)):
            kf = self._keyframes[k]
            if kf.target is not None:
                parts.append((between(self._kf_poses[c], self._kf_poses[k]), kf.target))
        return combine_targets(parts)

    def _candidate_points(self, c: int, m: int) -> FloatArray:
        """Raw scan points of keyframes ``c−m … c+m`` in ``c``'s frame, ``(M, 2)``."""
        parts = []
        for k in range(max(self._base, c - m), min(len(self._keyframes), c + m + 1)):
            pts = self._keyframes[k].points
            if pts is not None:
                rel = between(self._kf_poses[c], self._kf_poses[k])
                cs, sn = math.cos(rel[2]), math.sin(rel[2])
                parts.append(np.column_stack((rel[0] + cs * pts[:, 0] - sn * pts[:, 1],
                                              rel[1] + sn * pts[:, 0] + cs * pts[:, 1])))
        return np.vstack(parts) if parts else np.zeros((0, 2))

    def _refresh_recent(self, j: int, back: int = 1) -> None:
        for k in range(max(0, j - back), j):
            self._kf_poses[k] = self._graph.estimate(k)

    def _refresh_all(self) -> float:
        """Copy every keyframe estimate from iSAM2; return the largest translation moved."""
        n = len(self._keyframes)
        new = self._graph.estimates()[:n]
        old = self._kf_poses[:n]
        moved = float(np.max(np.hypot(new[:, 0] - old[:, 0], new[:, 1] - old[:, 1])))
        self._kf_poses[:n] = new
        return moved

    def _full_refresh(self) -> None:
        """Copy all keyframe estimates, move the trajectory rows, re-integrate if needed."""
        moved = self._refresh_all()
        self._last_full_refresh = len(self._keyframes) - 1
        self._stale = False
        # Only the latest refresh decides the rows recorded before it, so moving them (O(rows),
        # the longest part of a refresh) waits until the trajectory is read.
        self._row_move = (self._n_rows, self._kf_poses[: len(self._keyframes)].copy())
        if moved > self.config.pose_graph.reintegrate_threshold:
            self._reintegrate()

    def _apply_row_move(self) -> None:
        """Move the rows recorded before the latest full refresh onto its keyframe poses."""
        if self._row_move is not None:
            self._move_rows(*self._row_move)
            self._row_move = None

    def _move_rows(self, n: int, kf_poses: FloatArray) -> None:
        """Rows ``0 … n−1`` := their keyframe's pose in ``kf_poses`` ⊕ their offset."""
        kf = self._row_kf[:n]
        base = kf_poses[kf]
        rel = self._row_rel[:n]
        c, s = np.cos(base[:, 2]), np.sin(base[:, 2])
        rows = np.column_stack((
            base[:, 0] + c * rel[:, 0] - s * rel[:, 1],
            base[:, 1] + s * rel[:, 0] + c * rel[:, 1],
            np.angle(np.exp(1j * (base[:, 2] + rel[:, 2]))),
        ))
        # The row of the update in progress is appended by the base class afterwards.
        self._set_trajectory(np.arange(n), rows)

    def _reintegrate(self) -> None:
        """Re-integrate keyframe scans at their new poses after a closure moved them.

        Only the region that the scans of moved keyframes reach (at their old and new poses)
        is rebuilt, from every keyframe scan that reaches it, when that region covers less
        than ``region_rebuild_fraction`` of the grid; otherwise the whole grid. A keyframe
        counts as moved when its position plus its heading times the scan reach changed by
        more than half of ``reintegrate_threshold`` since its scan was integrated. This keeps
        a closure's cost proportional to the area it corrects, not to the map.
        """
        n = len(self._keyframes)
        ids = np.flatnonzero(self._has_scan[:n])
        if ids.size == 0:
            return
        new, old = self._kf_poses[ids], self._grid_poses[ids]
        grid = self.grid
        reach = self._scan_reach
        if grid.max_range is not None:
            reach = min(reach, grid.max_range)
        dth = np.abs(np.angle(np.exp(1j * (new[:, 2] - old[:, 2]))))
        shift = np.hypot(new[:, 0] - old[:, 0], new[:, 1] - old[:, 1]) + reach * dth
        moved = shift > 0.5 * self.config.pose_graph.reintegrate_threshold
        if not np.any(moved):
            return
        pts = np.vstack((new[moved, :2], old[moved, :2]))
        box = (pts[:, 0].min() - reach, pts[:, 0].max() + reach,
               pts[:, 1].min() - reach, pts[:, 1].max() + reach)
        gx0, gx1, gy0, gy1 = grid.extent
        share = ((min(box[1], gx1) - max(box[0], gx0)) * (min(box[3], gy1) - max(box[2], gy0))
                 / ((gx1 - gx0) * (gy1 - gy0)))
        if share >= self.config.pose_graph.region_rebuild_fraction:
            self.rebuild_grid([self._keyframes[i].scan for i in ids], new)  # type: ignore[misc]
            self._grid_poses[:n] = self._kf_poses[:n]
            return
        near = ((new[:, 0] >= box[0] - reach) & (new[:, 0] <= box[1] + reach)
                & (new[:, 1] >= box[2] - reach) & (new[:, 1] <= box[3] + reach))
        grid.rebuild_region([self._keyframes[i].scan for i in ids[near]],  # type: ignore[misc]
                            new[near], box)
        self._grid_poses[ids[moved]] = new[moved]

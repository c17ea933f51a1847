"""The pose graph side of the ``gtsam`` backend: adding keyframes and surviving failures.

A keyframe's scan is matched to the local map of the last keyframes; a match that agrees with
odometry adds a match factor beside the odometry factor; iSAM2 gets only the new factors. A
GTSAM failure falls back to the inflated odometry factor; a graph that cannot be rebuilt is
dead-reckoned and restarted at the next keyframe (see :mod:`pulslam.slam.gtsam_backend`).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from pulslam.errors import InvalidArgumentError, SlamError
from pulslam.slam.correlative import correlative_match
from pulslam.slam.gtsam_keyframes import GtsamState, Keyframe
from pulslam.slam.line_target import LineTarget, combine_targets
from pulslam.slam.matching import MatchResult
from pulslam.slam.uncertainty import se2_adjoint
from pulslam.types import FloatArray, Pose, Scan, between, compose, inverse_pose

UNKNOWN_AXIS_SIGMA = 1.0
"""Std (m or rad) substituted for an ``inf`` odometry variance when GTSAM needs a value."""

def _well_constrained(cov: FloatArray, sigma_xy: float, sigma_theta: float) -> bool:
    """Whether a match's ``(3, 3)`` covariance is below ``sigma_xy`` (m, every direction of
    the plane: a corridor's axis fails) and ``sigma_theta`` (rad)."""
    c = np.asarray(cov, dtype=np.float64)
    xy = 0.5 * (c[:2, :2] + c[:2, :2].T)
    return bool(np.linalg.eigvalsh(xy)[-1] <= sigma_xy**2 and c[2, 2] <= sigma_theta**2)


def overruled_match_covariance(cov: FloatArray, disagreement: Pose) -> FloatArray:
    """A match's covariance when it overrules the odometry: ``Σ + ¼ d dᵀ``.

    ``d`` ``(3,)`` is the match minus the odometry prediction (local frame). Either sensor
    may be the one that erred (wheel slip, or a match locked onto a look-alike structure:
    the Hessian of a wrong minimum is as sharp as that of the right one). Treating the truth
    as one of the two, with unknown odds ``p``, the pose varies by ``p(1 − p) d dᵀ`` ≤
    ``¼ d dᵀ`` around the mixture's mean; the bound is added so the estimate that follows
    the match stays consistent when the match was the wrong one.
    """
    d = np.asarray(disagreement, dtype=np.float64)
    out = np.asarray(cov, dtype=np.float64) + 0.25 * np.outer(d, d)
    return 0.5 * (out + out.T)


class GraphKeeping(GtsamState):
    """Keyframe nodes, their match and odometry factors, fallbacks and graph restarts."""

    def _add_keyframe(
        self, scan: Scan, points: FloatArray | None
    ) -> tuple[str, bool, dict[str, float], bool]:
        """Add keyframe ``j``; returns ``(status, degraded, extras, made)``.

        ``made`` is ``False`` only when the graph broke and could not be restarted: the
        update is then dead-reckoned (see the module docstring).
        """
        pg = self.config.pose_graph
        j = len(self._keyframes)
        i = self._anchor
        prev_pose = self._kf_poses[i]
        guess_pose = compose(prev_pose, self._rel)
        status, degraded = "ok", False
        extras: dict[str, float] = {}
        ref = self._reference()
        match_delta = match_cov = None
        odometry_ok = True
        if points is None:
            status, degraded = "scan_invalid", True
        elif ref is not None:
            pred, pred_cov = self._rel.copy(), self._rel_cov  # ref is the anchor i
            target = self._local_map(ref, pg.submap_keyframes)
            result = self._matcher.match(points, target, pred, pred_cov)
            m2, overrule = self._gate_match(result, pred, pred_cov)
            if m2 > pg.max_odometry_mahalanobis and not overrule:
                retried = self._retry_match(points, target, pred, pred_cov)
                if retried is not None:
                    result = retried
                    m2, overrule = self._gate_match(result, pred, pred_cov)
                    extras["match_retried"] = 1.0
            weak = self._weak_match(result)
            if weak is not None:
                result = weak
                m2, overrule = self._gate_match(result, pred, pred_cov)[0], False
                extras["match_poor_fit"] = 1.0
            extras["match_fitness"] = result.fitness
            extras["match_rmse"] = result.rmse
            if result.converged:
                extras["match_mahalanobis"] = m2
                if m2 <= pg.max_odometry_mahalanobis or overrule:
                    match_delta, match_cov = result.delta, result.covariance
                    guess_pose = compose(self._kf_poses[ref], result.delta)
                    if overrule:
                        # The odometry lied (wheel slip) and the match alone fixes every
                        # axis: the odometry factor is left out instead of pulling against it.
                        # Which of the two lied is not known (an aliased match is as sharp
                        # as a right one); optionally the match keeps their disagreement.
                        odometry_ok = False
                        if pg.overrule_keeps_disagreement:
                            match_cov = overruled_match_covariance(
                                match_cov, between(pred, result.delta))
                        extras["odometry_overruled"] = 1.0
                else:
                    status, degraded = "matcher_diverged", True
            else:
                status, degraded = "matcher_diverged", True

        self._graph.add_pose(j, guess_pose)
        if odometry_ok:
            self._add_odometry_factor(i, j, inflate=match_delta is None and ref is not None)
        if match_delta is not None:
            assert ref is not None and match_cov is not None
            self._graph.add_between(ref, j, match_delta, match_cov, kind="match")
            assert points is not None
            self._extra_matches(ref, j, points, guess_pose)
        try:
            self._graph.update()
        except SlamError:
            status, degraded = "optimizer_failed", True
            if not self._fallback_keyframe(i, j, compose(prev_pose, self._rel)):
                # Even odometry alone cannot be solved: start a fresh graph here (or keep
                # dead-reckoning until that works) instead of letting the error escape.
                self._lose_graph()
                return status, degraded, extras, self._try_restart(scan, points)
        if degraded:
            self._degraded_keyframes += 1

        self._keyframes.append(Keyframe(
            points=points, scan=scan if points is not None else None, row=self._n_rows,
            target=self._matcher.prepare(points) if points is not None else None))
        self._set_kf_pose(j, self._graph.estimate(j))
        self._grid_poses[j] = self._kf_poses[j]  # the base class integrates the scan here
        if points is not None:  # a new index: _has_scan[j] is still False
            self._mark_scan(j, scan)
        self._kf_poses[i] = self._graph.estimate(i)
        step = math.hypot(self._rel[0], self._rel[1])
        self._window.add_travel(step)
        self._links.append((i, j, step))
        self._odometer[j] = self._odometer[j - 1] + step
        self._anchor = j
        self._kf_cov = self._graph.marginal_covariance(j)
        self._rel = np.zeros(3)
        self._rel_cov = np.zeros((3, 3))
        self._rel_unknown = np.zeros(3, dtype=bool)

        cfg = self.config.loop_closure
        if cfg.enabled and points is not None and j % cfg.every == 0:
            self._try_loop_closure(j, points)
        return status, degraded, extras, True

    def _weak_match(self, result: MatchResult) -> MatchResult | None:
        """A poor-fit keyframe match made usable at a covariance × (min_fitness / fitness)²
        (``pose_graph.poor_fit_min_fitness``); ``None`` when it is not one or the option is off.
        """
        floor = self.config.pose_graph.poor_fit_min_fitness
        if floor <= 0.0 or result.status != "poor_fit" or result.fitness < floor:
            return None
        # the threshold the match failed: the matcher's own (an injected one may differ)
        threshold = float(getattr(self._matcher, "min_fitness", self.config.matcher.min_fitness))
        scale = (threshold / max(result.fitness, 1e-9)) ** 2
        return replace(result, covariance=result.covariance * scale, converged=True)

    def _gate_match(self, result: MatchResult, pred: Pose,
                    pred_cov: FloatArray) -> tuple[float, bool]:
        """``(m², overrule)`` of a keyframe match against the odometry prediction.

        ``m²`` is the squared Mahalanobis distance of the match from the prediction (``inf``
        when the match did not converge); ``overrule``: beyond the gate, but well constrained
        on its own (wheel slip, see the module docstring).
        """
        pg = self.config.pose_graph
        if not result.converged:
            return math.inf, False
        d = between(pred, result.delta)
        s = pred_cov + result.covariance
        s = s + np.diag(np.where(self._rel_unknown, UNKNOWN_AXIS_SIGMA**2, 0.0))
        try:
            m2 = float(d @ np.linalg.solve(s, d))
        except np.linalg.LinAlgError:
            m2 = math.inf
        overrule = m2 > pg.max_odometry_mahalanobis and _well_constrained(
            result.covariance, pg.overrule_sigma_xy, pg.overrule_sigma_theta)
        return m2, overrule

    def _retry_match(self, points: FloatArray, target: LineTarget, pred: Pose,
                     pred_cov: FloatArray) -> MatchResult | None:
        """The keyframe match once more, from a correlative search around the prediction.

        ICP started a few degrees off in a large turn (little overlap, far points paired
        wrongly) fails or stops in a side minimum; the odometry's own error then stays in the
        graph. The search covers ± ``retry_sigmas`` σ of the prediction in x, y and heading
        (capped), so the retried match still answers to the same odometry gate. ``None`` when
        the retry is off or the search has nothing to score.
        """
        pg = self.config.pose_graph
        if pg.retry_sigmas <= 0.0 or target.all_points is None or len(target.all_points) < 3:
            return None
        sig = np.sqrt(np.clip(np.diag(pred_cov), 0.0, None))
        window_xy = min(pg.retry_sigmas * max(float(sig[0]), float(sig[1])), pg.retry_max_xy)
        window_theta = min(pg.retry_sigmas * float(sig[2]), pg.retry_max_theta)
        found = correlative_match(points, target.all_points, pred, window_xy=window_xy,
                                  window_theta=window_theta, coarse_resolution=0.1,
                                  fine_resolution=0.05, angle_step=0.01)
        return self._matcher.match(points, target, found.pose)

    def _fallback_keyframe(self, i: int, j: int, guess: Pose) -> bool:
        """Node ``j`` with only the inflated odometry factor; ``False`` if GTSAM fails."""
        if self._graph.broken:
            return False
        try:
            self._graph.add_pose(j, guess)
            self._add_odometry_factor(i, j, inflate=True, fill_unknown=True)
            self._graph.update()
        except SlamError:
            return False
        return True

    def _extra_matches(self, ref: int, j: int, points: FloatArray, pose: Pose) -> None:
        """Match keyframe ``j`` to each of ``extra_match_keyframes`` older scans alone."""
        count = self.config.pose_graph.extra_match_keyframes
        k = ref - 1
        while count > 0 and k >= self._base:
            kf = self._keyframes[k]
            if kf.target is not None:
                count -= 1
                guess = between(self._kf_poses[k], pose)
                result = self._matcher.match(points, combine_targets([(np.zeros(3), kf.target)]),
                                             guess)
                corr = between(guess, result.delta)
                if result.converged and math.hypot(corr[0], corr[1]) < 0.2:
                    self._graph.add_between(k, j, result.delta, result.covariance, kind="match")
            k -= 1

    def _add_odometry_factor(
        self, i: int, j: int, *, inflate: bool, fill_unknown: bool = False
    ) -> None:
        pg = self.config.pose_graph
        if not pg.use_odometry_factor and not inflate and not fill_unknown:
            return
        cov = self._rel_cov * (pg.degraded_inflation if inflate else 1.0)
        unknown = self._rel_unknown
        if fill_unknown and np.any(unknown):
            cov = cov + np.diag(np.where(unknown, UNKNOWN_AXIS_SIGMA**2, 0.0))
            unknown = np.zeros(3, dtype=bool)
        if np.any(unknown):
            known = ~unknown
            info = np.zeros((3, 3))
            sub = cov[np.ix_(known, known)]
            info[np.ix_(known, known)] = np.linalg.inv(sub + 1e-12 * np.eye(len(sub)))
            self._graph.add_between(i, j, self._rel, information=info, kind="odometry")
        else:
            self._graph.add_between(i, j, self._rel, cov + 1e-12 * np.eye(3), kind="odometry")

    def _dead_reckoned_cov(self) -> FloatArray:
        """Covariance of ``anchor ⊕ rel``; ``rel``'s part inflated while the graph is lost."""
        ad = se2_adjoint(inverse_pose(self._rel))
        rel_cov = self._rel_cov * (self.config.pose_graph.degraded_inflation if self._lost
                                   else 1.0)
        cov = ad @ self._kf_cov @ ad.T + rel_cov
        if np.any(self._rel_unknown):
            cov = cov + np.diag(np.where(self._rel_unknown, UNKNOWN_AXIS_SIGMA**2, 0.0))
        return 0.5 * (cov + cov.T)

    def _lose_graph(self) -> None:
        """The graph is broken: dead-reckon from the anchor until a restart succeeds.

        The keyframe poses keep their last copied estimates (a broken iSAM2 is not asked
        again); the trajectory rows are moved onto them.
        """
        self._lost = True
        if self._stale:
            self._row_move = None  # superseded: every row is moved onto the current poses
            self._move_rows(self._n_rows, self._kf_poses)
            self._stale = False

    def _try_restart(self, scan: Scan, points: FloatArray | None) -> bool:
        """A fresh pose graph whose first node is a new keyframe at the dead-reckoned pose.

        Its prior is the dead-reckoned pose and covariance, so the uncertainty carries over.
        Returns whether it worked (else the backend keeps dead-reckoning).
        """
        j = len(self._keyframes)
        pose = compose(self._kf_poses[self._anchor], self._rel)
        cov = self._dead_reckoned_cov() + 1e-12 * np.eye(3)
        try:
            self._graph.restart(j, pose, cov, self._kf_poses[:j])
            kf_cov = self._graph.marginal_covariance(j)
        except (SlamError, InvalidArgumentError):
            return False
        self._restarts += 1
        self._lost = False
        self._base = j
        self._keyframes.append(Keyframe(
            points=points, scan=scan if points is not None else None, row=self._n_rows,
            target=self._matcher.prepare(points) if points is not None else None))
        self._set_kf_pose(j, pose)
        self._grid_poses[j] = pose
        if j > 0:
            self._odometer[j] = self._odometer[j - 1] + math.hypot(self._rel[0], self._rel[1])
        if points is not None:  # a new index: _has_scan[j] is still False
            self._mark_scan(j, scan)
        self._anchor = j
        self._kf_cov = kf_cov
        self._rel = np.zeros(3)
        self._rel_cov = np.zeros((3, 3))
        self._rel_unknown = np.zeros(3, dtype=bool)
        self._degraded_keyframes += 1
        return True

    def _restart_at(self, j: int) -> None:
        """Restart the broken graph at existing keyframe ``j`` (its pose and covariance)."""
        try:
            self._graph.restart(j, self._kf_poses[j], self._kf_cov + 1e-12 * np.eye(3),
                                self._kf_poses[:j])
        except (SlamError, InvalidArgumentError):
            self._lose_graph()
            return
        self._restarts += 1
        self._base = j

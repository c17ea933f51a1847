"""Loop closures of the ``gtsam`` backend: gated search, window search, keyframe re-use.

Three ways an old keyframe joins the current one (each logged in :meth:`closure_records`):

* **gate**: candidates inside the Mahalanobis gate (:mod:`pulslam.slam.loop_closure`),
  verified by ICP from the prediction; robust (Cauchy) factors;
* **window**: when the gate finds nothing after a long drive, a correlative search over a
  window grown with the travel (:mod:`pulslam.slam.loop_search`), confirmed by a second
  match; Gaussian factors;
* **place** (:mod:`pulslam.slam.gtsam_places`): a place descriptor
  (:mod:`pulslam.slam.place_recognition`) searched over the old keyframes beyond the gate's
  reach, verified by correlative + ICP matching from the descriptor's yaw; such closures
  enter the graph only as a group of mutually consistent ones
  (:mod:`pulslam.slam.closure_consistency`); Gaussian factors;
* **reuse**: back at an old keyframe, it becomes the anchor instead of a new node.
"""

from __future__ import annotations

import math

import numpy as np

from pulslam.errors import SlamError
from pulslam.slam.closure_consistency import ClosureHypothesis
from pulslam.slam.consistency import innovation_nis, relative_covariance
from pulslam.slam.gtsam_places import PlaceClosures
from pulslam.slam.loop_closure import Candidate, Verdict
from pulslam.slam.loop_search import WindowClosure, implied_correction
from pulslam.slam.uncertainty import se2_adjoint
from pulslam.types import FloatArray, Pose, between, compose, inverse_pose


class ClosureSearch(PlaceClosures):
    """Finding, verifying and adding loop closures; re-anchoring on old keyframes."""

    def closure_records(self) -> dict[str, object]:
        """Loop closures tried so far: counts and one record per verified or rejected match.

        Each record: ``keyframe``, ``candidate`` (and their trajectory ``row`` /
        ``candidate_row``), ``source`` (``gate``: the Mahalanobis-gated
        search; ``window``: the travel-grown window search; ``place``: the place descriptor;
        ``reuse``: keyframe re-use),
        ``outcome`` (``accepted``, ``rejected``, ``unconfirmed``: a window match never paired
        or a place match whose group is still open),
        ``reason`` of a rejection (for gated matches also ``innovation`` and
        ``innovation_run``: see ``loop_closure.innovation_gate``), ``correction_m`` (match vs
        prediction), for verified matches ``delta`` (the candidate-to-keyframe pose
        measured), for gated ones also ``fitness`` and, with the innovation gate on, ``nis``
        (the match's χ² against the graph), for window matches
        ``score`` (correlative) and for place matches ``score`` (descriptor distance). Place
        matches are ``rejected`` for ``drift`` (too large a correction), ``window`` (ICP left
        the search window), ``inconsistent`` (contradicts an accepted group), ``no_group``
        (none formed within ``consistency_horizon``) or a failed check.
        """
        records = [dict(r) for r in self._closure_log]
        if self._window.pending is not None:
            for r in records:
                if (r["source"] == "window" and r["outcome"] == "pending"
                        and r["keyframe"] == self._window.pending.keyframe):
                    r["outcome"] = "waiting"
        for r in records:
            if r["outcome"] == "pending":
                r["outcome"] = "unconfirmed"
        count: dict[str, int] = {}
        for r in records:
            k = f"{r['source']}_{r['outcome']}"
            count[k] = count.get(k, 0) + 1
        return {"accepted": self._loops, "rejected": self._rejected,
                "window_searches": self._window_searches, "by_kind": count,
                "records": records}

    def _covariance_floor(self, c: int) -> tuple[float, float]:
        """The window search's least half-widths from the marginals of ``c`` and the current
        keyframe (:meth:`WindowSearch.covariance_floor`); none when ``c``'s is unavailable."""
        if self.config.loop_closure.window_sigmas <= 0.0:
            return (0.0, 0.0)
        try:
            cov_c = self._graph.marginal_covariance(c)
        except SlamError:
            return (0.0, 0.0)
        return self._window.covariance_floor(cov_c, self._kf_cov)

    def _innovation(self, c: int, j: int, predicted: Pose, measured: Pose,
                    covariance: FloatArray) -> float | None:
        """χ² of a closure match ``c`` → ``j`` against the graph, or None when not gated.

        The graph's own marginal of the relative pose (:func:`relative_covariance` of the
        joint marginal of ``x_c``, ``x_j``) plus the closure's covariance is what the
        disagreement between prediction and match should follow (χ²₃). A match beyond
        ``loop_closure.innovation_gate`` contradicts what the graph already knows: more
        likely a wrong or biased match than news, and at its own weight it would pull the
        estimate and shrink the covariance. Computed only when the gate is on (> 0).
        """
        if self.config.loop_closure.innovation_gate <= 0.0:
            return None
        try:
            joint = self._graph.pair_marginal_covariance(c, j)
        except SlamError:
            return None
        rel_cov = relative_covariance(self._kf_poses[c], self._kf_poses[j], joint)
        return innovation_nis(predicted, measured, rel_cov, covariance)

    def _in_contradicted_run(self, odometer: float) -> bool:
        """Whether a closure at ``odometer`` m follows a refused one by < ``closure_spacing``.

        Closures of one revisit a few decimetres apart share their error (``docs/slam.md``,
        NEES: correlation 0.65–0.9): when the gate refuses one, the next ones of the run
        carry the same error, and as the graph's own uncertainty allows each of them a little
        they would add up to what the first was refused for. The run is judged by its
        refused member; it ends after ``closure_spacing`` m of travel without a refusal.
        """
        spacing = self.config.loop_closure.closure_spacing
        self._contradicted = [o for o in self._contradicted if odometer - o < spacing]
        return bool(self._contradicted)

    def _run_length(self, odometer: float) -> int:
        """k of a gated closure at ``odometer`` m: 1 + accepted ones within the spacing."""
        spacing = self.config.loop_closure.closure_spacing
        self._recent_closures = [o for o in self._recent_closures if odometer - o < spacing]
        return 1 + len(self._recent_closures)

    def _try_reuse(self, points: FloatArray) -> bool:
        """Re-anchor on an old keyframe where the robot is back instead of adding a node.

        An old keyframe (≥ ``min_separation`` keyframes older than the newest) within
        ``reuse_distance`` / ``reuse_rotation`` of the predicted pose whose map the scan
        matches (loop-closure verification, and a correction of the prediction below
        ``reuse_max_correction`` and ``reuse_max_rotation``) becomes the anchor: ``rel``
        restarts from the match. The first time two keyframes are joined this way a robust
        factor links them (the anchor's odometry composed with the inverse match), unless
        ``loop_closure.innovation_gate`` finds that link contradicts the graph (then no
        re-use). The graph then grows with the explored area, not with time.
        """
        pg = self.config.pose_graph
        if not pg.reuse_keyframes:
            return False
        last = len(self._keyframes) - 1 - self.config.loop_closure.min_separation
        if last < 0:
            return False
        i = self._anchor
        pred = compose(self._kf_poses[i], self._rel)
        # A box test first: on a 10,000-keyframe graph the exact distances and angle
        # differences of every keyframe would cost more than the rest of the update.
        r = pg.reuse_distance
        xy = self._kf_poses[self._base : last + 1, :2]
        near = np.flatnonzero((np.abs(xy[:, 0] - pred[0]) <= r)
                              & (np.abs(xy[:, 1] - pred[1]) <= r)) + self._base
        if near.size == 0:
            return False
        d = self._kf_poses[near] - pred
        dist = np.hypot(d[:, 0], d[:, 1])
        dth = np.abs(np.angle(np.exp(1j * d[:, 2])))
        ok = (dist <= r) & (dth <= pg.reuse_rotation) & self._has_scan[near]
        if not np.any(ok):
            return False
        c = int(near[ok][np.argmin(dist[ok])])
        guess = between(self._kf_poses[c], pred)
        result = self._matcher.match(points, self._candidate_map(c), guess)
        verdict = self._detector.verify(result, guess)
        turn = abs(between(guess, result.delta)[2])
        if (not verdict.accepted or verdict.correction > pg.reuse_max_correction
                or turn > pg.reuse_max_rotation):
            return False
        if c != i and (min(i, c), max(i, c)) not in self._linked:
            m_inv = inverse_pose(result.delta)
            meas = compose(self._rel, m_inv)
            ad = se2_adjoint(result.delta)
            cov = ad @ (self._rel_cov + self._closure_cov(result.covariance)) @ ad.T
            cov = 0.5 * (cov + cov.T) + 1e-12 * np.eye(3)
            lc = self.config.loop_closure
            nis = self._innovation(i, c, between(self._kf_poses[i], self._kf_poses[c]), meas,
                                   cov)
            if nis is not None and nis > lc.innovation_gate:
                return False
            self._graph.add_between(i, c, meas, cov, kind="loop", robust=lc.robust_kernel,
                                    kernel_width=lc.kernel_width)
            try:
                self._graph.update()
            except SlamError:
                if self._graph.broken:
                    self._lose_graph()
                return False
            self._linked.add((min(i, c), max(i, c)))
            self._links.append((i, c, 0.0))
            self._loops += 1
            self._log_closure(i, c, "reuse", "accepted", "ok", verdict.correction,
                              delta=result.delta,
                              covariance=self._closure_cov(result.covariance),
                              row=self._n_rows)
            self._stale = True
            self._kf_poses[c] = self._graph.estimate(c)
        self._window.closed()
        self._anchor = c
        self._rel = result.delta.copy()
        self._rel_cov = self._closure_cov(result.covariance)
        self._rel_unknown = np.zeros(3, dtype=bool)
        self._kf_cov = self._graph.marginal_covariance(c)
        return True

    def _try_loop_closure(self, j: int, points: FloatArray) -> None:
        """Gated search, else (when due) the window search; refresh the poses after a closure.

        A gated closure enters with k × its covariance, k − 1 the accepted gated closures
        less than ``closure_spacing`` m of travel before it. Closures of one revisit a few
        decimetres apart match the same scans of the same place, so their errors are nearly
        the same; at full weight they would count that one error many times over and make the
        covariance over-confident (``benchmarks/nees.py``).
        """
        cfg = self.config.loop_closure
        usable = self._has_scan[: j + 1].copy()
        usable[: self._base] = False  # keyframes before a graph restart are no longer nodes
        cands = self._detector.candidates(j, self._kf_poses[j], self._kf_cov,
                                          self._kf_poses[: j + 1], usable & self._trusted(j))
        accepted = False
        largest = 0.0
        for cand in cands:
            target = self._candidate_map(cand.index)
            predicted = between(self._kf_poses[cand.index], self._kf_poses[j])
            result = self._matcher.match(points, target, predicted)
            verdict = self._detector.verify(result, predicted)
            run = self._run_length(float(self._odometer[j]))
            cov = run * self._closure_cov(result.covariance)
            nis = (self._innovation(cand.index, j, predicted, result.delta, cov)
                   if verdict.accepted else None)
            if nis is not None and nis > cfg.innovation_gate:
                verdict = Verdict(False, "innovation", verdict.correction)
                self._contradicted.append(float(self._odometer[j]))
            elif nis is not None and self._in_contradicted_run(float(self._odometer[j])):
                verdict = Verdict(False, "innovation_run", verdict.correction)
            if not verdict.accepted:
                self._rejected += 1
                self._log_closure(j, cand.index, "gate", "rejected", verdict.reason,
                                  verdict.correction, delta=result.delta, covariance=cov,
                                  fitness=result.fitness, nis=nis)
                continue
            self._graph.add_between(cand.index, j, result.delta, cov, kind="loop",
                                    robust=cfg.robust_kernel, kernel_width=cfg.kernel_width)
            try:
                self._graph.update()
            except SlamError:
                self._rejected += 1
                self._log_closure(j, cand.index, "gate", "rejected", "optimizer",
                                  verdict.correction)
                if self._graph.broken:
                    # Keyframe j was committed: re-anchor a fresh graph on it.
                    self._restart_at(j)
                    return
                continue
            self._loops += 1
            self._recent_closures.append(float(self._odometer[j]))
            self._links.append((cand.index, j, 0.0))
            self._log_closure(j, cand.index, "gate", "accepted", "ok", verdict.correction,
                              delta=result.delta, covariance=cov, fitness=result.fitness,
                              nis=nis)
            accepted = True
            largest = max(largest, verdict.correction)
            if self._pool.waiting():  # a gated closure can complete a waiting group
                largest = max(largest, self._pool_closure(ClosureHypothesis(
                    j, cand.index, result.delta, cov, float(self._odometer[j]), "gate",
                    0.0, committed=True), verdict.correction))
        if accepted:
            self._window.closed()
        elif (self._window.due(j, revisit=self._far_revisit(j, cands))
              or (cfg.consistency_window and self._window_waiting())):
            largest = self._try_window_closure(
                j, points, extra=cfg.window_after_failed_gate and not self._window.by_travel())
            accepted = largest > 0.0
        if cfg.place_recognition:
            placed = self._try_place_closure(j, points, searching=not accepted)
            largest = max(largest, placed)
            accepted = accepted or placed > 0.0
        if not accepted:
            return
        pg = self.config.pose_graph
        # A closure that barely corrects the prediction moves only nearby poses: refreshing
        # the recent keyframes is enough (O(1)); larger corrections, and every
        # ``full_refresh_every`` keyframes, copy all estimates and move the trajectory (O(n)).
        if largest > pg.refresh_threshold or j - self._last_full_refresh >= pg.full_refresh_every:
            self._full_refresh()
        else:
            self._set_kf_pose(j, self._graph.estimate(j))
            self._refresh_recent(j)
            self._stale = True
        self._kf_cov = self._graph.marginal_covariance(j)

    def _try_window_closure(self, j: int, points: FloatArray, extra: bool = False) -> float:
        """The travel-grown window search (:mod:`pulslam.slam.loop_search`).

        ``extra``: the search is due only because a gated revisit failed
        (``window_after_failed_gate``). Such a search, and an expanded one
        (``window_expand``), must find an unambiguous match (``window_extra_max_ambiguity``).
        Returns the largest correction (m) of the closures added, 0 when none was.
        """
        cfg = self.config.loop_closure
        usable = self._has_scan[: j + 1].copy()
        usable[: self._base] = False
        pick = self._window.candidate(j, self._kf_poses[j], self._kf_poses[: j + 1], usable,
                                      self._travel_to(j))
        if pick is None:
            return 0.0
        c, path = pick
        self._window_searches += 1
        predicted = between(self._kf_poses[c], self._kf_poses[j])
        cand_points = self._candidate_points(c, cfg.window_map_keyframes)
        scale = 1.0
        floor = self._covariance_floor(c)
        found = self._window.match(points, cand_points, predicted, path, floor=floor)
        expand = cfg.window_failed_gate_expand if extra else cfg.window_expand
        if expand > 1.0 and self._window.at_edge(found, predicted, path, floor=floor):
            # The best pose lies on the border: the peak is likely beyond it (the drift
            # outgrew its travel bound, e.g. a poor closure on the way). Search once wider.
            scale = expand
            found = self._window.match(points, cand_points, predicted, path, scale, floor)
        w, wt = self._window.window(path, scale, floor)
        if found.score < cfg.window_min_score:
            return 0.0
        kind = self._window.verdict(found, predicted, extra=extra or scale > 1.0)
        if kind == "ambiguous":
            self._rejected += 1
            self._log_closure(j, c, "window", "rejected", "ambiguous", 0.0, found.score,
                              ambiguity=found.ambiguity)
            return 0.0
        result = self._matcher.match(points, self._candidate_map(c, cfg.window_map_keyframes),
                                     found.pose)
        verdict = self._detector.verify(result, found.pose)
        shift = between(predicted, result.delta)
        correction = math.hypot(shift[0], shift[1])
        if verdict.accepted and (max(abs(shift[0]), abs(shift[1])) > w or abs(shift[2]) > wt):
            verdict = Verdict(False, "window", verdict.correction)  # ICP left the window
        if not verdict.accepted:
            self._rejected += 1
            self._log_closure(j, c, "window", "rejected", verdict.reason, correction,
                              found.score, ambiguity=found.ambiguity)
            return 0.0
        cov, axis = self._axial_cov(self._closure_cov(result.covariance), found, result.delta,
                                    c, kind == "axial")
        self._log_closure(j, c, "window", "pending", "ok", correction, found.score,
                          delta=result.delta, ambiguity=found.ambiguity, covariance=cov,
                          heading_correction=shift[2], axial=(found, axis))
        if cfg.consistency_window:
            return self._pool_closure(ClosureHypothesis(
                j, c, result.delta, cov, float(self._odometer[j]), "window", found.score),
                correction)
        closure = WindowClosure(
            keyframe=j, candidate=c, delta=result.delta, covariance=cov,
            correction=implied_correction(self._kf_poses[c], self._kf_poses[j], result.delta),
            score=found.score, axis=axis)
        pair = self._window.confirm(closure, self._kf_poses[j])
        if not pair:
            return 0.0
        return self._add_group([ClosureHypothesis(
            cl.keyframe, cl.candidate, cl.delta, cl.covariance, 0.0, "window", cl.score)
            for cl in pair], j, correction)

    def _far_revisit(self, j: int, cands: list[Candidate]) -> bool:
        """Whether the failed gated candidates make a revisit (see
        :meth:`WindowSearch.failed_gate_far`)."""
        if not cands:
            return False
        travel = self._travel_to(j)  # cached per keyframe; gates fail rarely
        return self._window.failed_gate_far([float(travel[c.index]) for c in cands])

    def _window_waiting(self) -> bool:
        """Window hypotheses wait in the pool: search at every loop-closure keyframe."""
        return (self._window.by_travel()
                and any(h.source == "window" for h in self._pool.pool))

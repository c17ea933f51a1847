"""Loop closures of the ``gtsam`` backend: gated search, window search, keyframe re-use.

Three ways an old keyframe joins the current one (each logged in :meth:`closure_records`):

* **gate**: candidates inside the Mahalanobis gate (:mod:`pulslam.slam.loop_closure`),
  verified by ICP from the prediction; robust (Cauchy) factors;
* **window**: when the gate finds nothing after a long drive, a correlative search over a
  window grown with the travel (:mod:`pulslam.slam.loop_search`), confirmed by a second
  match; Gaussian factors;
* **place**: a place descriptor (:mod:`pulslam.slam.place_recognition`) searched over the
  old keyframes beyond the gate's reach, verified by correlative + ICP matching from the
  descriptor's yaw; such closures enter the graph only as a group of mutually consistent
  ones (:mod:`pulslam.slam.closure_consistency`); Gaussian factors;
* **reuse**: back at an old keyframe, it becomes the anchor instead of a new node.
"""

from __future__ import annotations

import math

import numpy as np

from pulslam.errors import SlamError
from pulslam.slam.closure_consistency import ClosureHypothesis, ConsistencyModel, ConsistencyPool
from pulslam.slam.config import LoopClosureConfig
from pulslam.slam.consistency import innovation_nis, relative_covariance
from pulslam.slam.correlative import RIVAL_SEPARATION, CorrelativeResult, correlative_match
from pulslam.slam.gtsam_keyframes import GtsamState
from pulslam.slam.line_target import rotate_vectors
from pulslam.slam.loop_closure import Candidate, Verdict
from pulslam.slam.loop_search import (
    WindowClosure,
    ambiguity_verdict,
    graph_travel,
    implied_correction,
    widen_along_axis,
)
from pulslam.slam.place_recognition import PlaceIndex
from pulslam.slam.uncertainty import heading_std, se2_adjoint
from pulslam.types import FloatArray, Pose, between, compose, inverse_pose


def place_search_state(config: LoopClosureConfig) -> tuple[PlaceIndex, ConsistencyPool]:
    """A fresh descriptor index and consistency pool for the ``loop_closure`` settings."""
    model = ConsistencyModel(chi2=config.consistency_chi2, sigma_base=config.consistency_sigma,
                             sigma_drift=config.consistency_drift)
    return (PlaceIndex(config.place_rings, config.place_sectors, config.place_radius),
            ConsistencyPool(model, config.consistency_min_group, config.consistency_min_span,
                            config.consistency_horizon, config.consistency_dominance))


class ClosureSearch(GtsamState):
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

    def _log_closure(self, j: int, c: int, source: str, outcome: str, reason: str,
                     correction: float, score: float | None = None,
                     delta: Pose | None = None, ambiguity: float | None = None,
                     covariance: FloatArray | None = None, row: int | None = None,
                     fitness: float | None = None, nis: float | None = None,
                     heading_correction: float | None = None,
                     axial: tuple[CorrelativeResult, FloatArray | None] | None = None,
                     ) -> None:
        rec: dict[str, object] = {"keyframe": j, "candidate": c,
                                  "row": self._keyframes[j].row if row is None else row,
                                  "candidate_row": self._keyframes[c].row, "source": source,
                                  "outcome": outcome, "reason": reason,
                                  "correction_m": round(float(correction), 4)}
        if delta is not None:
            rec["delta"] = [round(float(v), 5) for v in delta]
        if covariance is not None:
            rec["covariance"] = [[float(v) for v in r] for r in np.asarray(covariance)]
        if score is not None:
            rec["score"] = round(float(score), 4)
        if ambiguity is not None:
            rec["ambiguity"] = round(float(ambiguity), 4)
        if fitness is not None:
            rec["fitness"] = round(float(fitness), 4)
        if nis is not None:
            rec["nis"] = round(float(nis), 4)
        if heading_correction is not None:
            rec["heading_correction_rad"] = round(float(heading_correction), 5)
        if axial is not None and axial[1] is not None:
            found, axis = axial
            rec["axis"] = [round(float(v), 4) for v in axis]
            rec["axial_extent_m"] = round(max(float(found.axis_extent), RIVAL_SEPARATION), 3)
            rec["lateral_ambiguity"] = round(float(found.lateral_ambiguity), 4)
        self._closure_log.append(rec)

    def _closure_cov(self, covariance: FloatArray) -> FloatArray:
        """A closure match's covariance: the matcher's × ``loop_closure.covariance_scale``.

        Scans of one place taken minutes apart from other viewpoints disagree more than
        consecutive scans: the matcher's covariance, calibrated on consecutive pairs, is
        over-confident for them (``benchmarks/nees.py``).
        """
        return self.config.loop_closure.covariance_scale * np.asarray(covariance)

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

    def _axial_cov(self, cov: FloatArray, found: CorrelativeResult, delta: Pose, c: int,
                   axial: bool) -> tuple[FloatArray, FloatArray | None]:
        """An axial match's covariance widened along its axis, and the axis (world frame).

        The widening is ``axial_sigma`` (large): the match does not tell where along the axis
        the keyframe is — the ridge may reach beyond the window, and a closure weighted by the
        ridge's extent still pulls the estimate towards the wrong door. A unique match is
        returned unchanged, with no axis.
        """
        if not axial or found.axis is None:
            return cov, None
        widened, _ = widen_along_axis(cov, found.axis, self.config.loop_closure.axial_sigma,
                                      delta)
        return widened, rotate_vectors(float(self._kf_poses[c][2]), found.axis)[0]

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

    def _trusted(self, j: int) -> FloatArray:
        """``(j+1,) bool``: keyframes close enough to ``j`` in travel for a local search.

        A keyframe whose drift bound (``window_base + window_drift · travel``) exceeds
        ``gate_window_max`` (at most ``window_max``) may be metres from where the estimate
        puts it; a match found by ICP near the estimate (a corridor's next door) would lock
        that drift in. Such keyframes are left to the window search, which searches the whole
        bound and wants a second, agreeing match. The odometer gives an upper
        bound of the travel; the graph search runs only when that bound is not enough.
        """
        cfg = self.config.loop_closure
        n = j + 1
        if not cfg.window_search:
            return np.ones(n, dtype=bool)
        limit = ((min(cfg.gate_window_max, cfg.window_max) - cfg.window_base)
                 / max(cfg.window_drift, 1e-12))
        odometer = self._odometer[:n]
        if odometer[j] - odometer[0] <= limit:
            return np.ones(n, dtype=bool)
        return self._travel_to(j) <= limit

    def _travel_to(self, j: int) -> FloatArray:
        """``(j+1,)`` shortest travel (m) from each keyframe to ``j`` through the graph.

        Odometry links weigh the distance driven, loop closures and re-use links nothing:
        the drift between two keyframes is bounded by the travel that separates them.
        Unconnected keyframes (before a graph restart) are ``inf`` away.
        """
        if self._travel_cache is not None and self._travel_cache[0] == j:
            return self._travel_cache[1]
        travel = graph_travel(self._links, j)
        self._travel_cache = (j, travel)
        return travel

    def _mark(self, source: str, keys: set[tuple[int, int]], outcome: str, reason: str) -> None:
        """Set the outcome of the pending logged ``source`` matches ``(keyframe, candidate)``."""
        for rec in self._closure_log:
            if (rec["source"] == source and rec["outcome"] == "pending"
                    and (rec["keyframe"], rec["candidate"]) in keys):
                rec["outcome"], rec["reason"] = outcome, reason

    def _try_place_closure(self, j: int, points: FloatArray, searching: bool) -> float:
        """Describe keyframe ``j``; if ``searching``, look for its place among old keyframes.

        Only keyframes beyond the gate's travel bound (:meth:`_trusted`) are searched: nearer
        ones are the gate's. The best descriptor match is verified by a correlative search
        around the descriptor's hypothesis (same place, its yaw), ICP and the usual checks,
        must correct the estimate by less than ``window_base + place_max_drift · travel``,
        and then waits in the consistency pool for a group. Returns the largest correction
        (m) of the closures added, 0 when none was.
        """
        cfg = self.config.loop_closure
        desc = self._places.describe(self._candidate_points(j, cfg.place_map_keyframes))
        for h in self._pool.expire(float(self._odometer[j])):
            self._rejected += 1
            self._mark(h.source, {(h.keyframe, h.candidate)}, "rejected", "no_group")
        self._drop_stale()
        if not searching:
            self._places.add(j, desc)
            return 0.0
        last = j - cfg.min_separation
        eligible = np.zeros(j + 1, dtype=bool)
        if last >= self._base:
            eligible[self._base : last + 1] = self._has_scan[self._base : last + 1]
            eligible &= ~self._trusted(j)
        matches = self._places.query(desc, eligible, cfg.place_candidates,
                                     cfg.place_max_distance) if np.any(eligible) else []
        self._places.add(j, desc)
        if not matches:
            return 0.0
        return self._verify_place(j, points, matches[0].keyframe, matches[0].yaw,
                                  matches[0].distance)

    def _verify_place(self, j: int, points: FloatArray, c: int, yaw: float,
                      distance: float) -> float:
        """Geometric check of a descriptor match ``c`` → ``j``; pool it; add a released group."""
        cfg = self.config.loop_closure
        hypothesis = np.array([0.0, 0.0, yaw])
        found = correlative_match(points, self._candidate_points(c, cfg.window_map_keyframes),
                                  hypothesis, window_xy=cfg.place_window,
                                  window_theta=cfg.place_window_theta)
        predicted = between(self._kf_poses[c], self._kf_poses[j])
        if found.score < cfg.window_min_score:
            return 0.0  # no overlap worth an ICP: the descriptor was wrong (not logged)
        result = self._matcher.match(points, self._candidate_map(c, cfg.window_map_keyframes),
                                     found.pose)
        verdict = self._detector.verify(result, found.pose)
        step = between(found.pose, result.delta)
        shift = between(predicted, result.delta)
        correction = math.hypot(shift[0], shift[1])
        travel = float(self._travel_to(j)[c])
        if verdict.accepted and (math.hypot(step[0], step[1]) > cfg.place_window
                                 or abs(step[2]) > cfg.place_window_theta):
            verdict = Verdict(False, "window", verdict.correction)  # ICP left the window
        elif verdict.accepted and correction > cfg.window_base + cfg.place_max_drift * travel:
            verdict = Verdict(False, "drift", verdict.correction)
        elif verdict.accepted and abs(shift[2]) > self._place_heading_bound(c):
            verdict = Verdict(False, "heading", verdict.correction)  # a symmetric place
        kind = ambiguity_verdict(found, cfg.place_max_ambiguity, cfg.axial_closures)
        if verdict.accepted and kind == "ambiguous":
            verdict = Verdict(False, "ambiguous", verdict.correction)  # a corridor's next door
        if not verdict.accepted:
            self._rejected += 1
            self._log_closure(j, c, "place", "rejected", verdict.reason, correction, distance,
                              delta=result.delta, ambiguity=found.ambiguity,
                              heading_correction=shift[2])
            return 0.0
        cov, axis = self._axial_cov(self._closure_cov(result.covariance), found, result.delta,
                                    c, kind == "axial")
        self._log_closure(j, c, "place", "pending", "ok", correction, distance,
                          delta=result.delta, ambiguity=found.ambiguity, covariance=cov,
                          heading_correction=shift[2], axial=(found, axis))
        return self._pool_closure(
            ClosureHypothesis(j, c, result.delta, cov, float(self._odometer[j]), "place",
                              distance), correction)

    def _place_heading_bound(self, c: int) -> float:
        """Largest heading correction a place closure to keyframe ``c`` may make, rad.

        ``place_heading_sigmas · (σθ_j + σθ_c)`` from the marginals of the current keyframe and
        of ``c`` (their sum bounds the std of the relative heading whatever their
        correlation), at least ``place_heading_floor``. Measured on the Infinite Corridor:
        right place closures turn the estimate by ≤ 2.1 of these σ, with the odometry's
        drift doubled too; the wrong ones an 8 m laser let through turn it by π/2 or π
        (≥ 12 σ).
        """
        cfg = self.config.loop_closure
        if cfg.place_heading_sigmas <= 0.0:
            return math.inf
        try:
            sigma_c = heading_std(self._graph.marginal_covariance(c))
        except SlamError:
            return math.inf
        return max(cfg.place_heading_floor,
                   cfg.place_heading_sigmas * (heading_std(self._kf_cov) + sigma_c))

    def _drop_stale(self) -> None:
        """Empty the pool if the graph was restarted under it (its keyframes left the graph)."""
        if any(min(h.candidate, h.keyframe) < self._base for h in self._pool.pool):
            for h in self._pool.clear():
                self._rejected += 0 if h.committed else 1
                self._mark(h.source, {(h.keyframe, h.candidate)}, "rejected", "restart")

    def _pool_closure(self, hypothesis: ClosureHypothesis, correction: float) -> float:
        """Put a verified closure in the consistency pool; add the group it completes, if any."""
        self._drop_stale()
        group, rejected = self._pool.add(hypothesis, self._kf_poses, self._odometer)
        for h in rejected:
            self._rejected += 1
            self._mark(h.source, {(h.keyframe, h.candidate)}, "rejected", "inconsistent")
        if not group:
            return 0.0
        return self._add_group(group, group[-1].keyframe, correction)

    def _add_group(self, group: list[ClosureHypothesis], j: int, correction: float) -> float:
        """Add mutually confirmed closures (Gaussian factors); returns the correction or 0."""
        for h in group:
            # Gaussian, not robust: after a long drift a true closure's residual is many σ.
            self._graph.add_between(h.candidate, h.keyframe, h.delta,
                                    h.covariance + 1e-12 * np.eye(3), kind="loop")
        try:
            self._graph.update(extra_iterations=2)
        except SlamError:
            self._rejected += len(group)
            for h in group:
                self._mark(h.source, {(h.keyframe, h.candidate)}, "rejected", "optimizer")
            if self._graph.broken:
                self._restart_at(j)
            return 0.0
        self._loops += len(group)
        self._links.extend((h.candidate, h.keyframe, 0.0) for h in group)
        for h in group:
            self._mark(h.source, {(h.keyframe, h.candidate)}, "accepted", "ok")
        self._window.closed()
        return max(correction, self.config.pose_graph.refresh_threshold * 2)

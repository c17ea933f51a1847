"""Pairwise consistent measurement sets (PCM) of loop closures (Mangelson et al. 2018).

A closure found without the estimate's help (a place descriptor, a wide window) may be the
place next door: each such match alone is only a hypothesis. Two closures ``a = (i₁ → j₁,
z₁)`` and ``b = (i₂ → j₂, z₂)`` are *consistent* when the cycle they close with the chain of
keyframes between their ends is the identity:

    e = Log( z₁⁻¹ · T(i₁ → i₂) · z₂ · T(j₂ → j₁) ),

``T(a → b)`` the relative pose of the current estimates (accurate over a short chain even
when both ends are metres off in the world), within ``chi2`` of the covariance
``Σ_z₁ + Σ_z₂ + diag(σ_t², σ_t², σ_θ²)``, ``σ_t = sigma_base + sigma_drift · s`` and
``σ_θ = theta_base + theta_drift · s``, ``s`` the distance driven along both chains. Aliased
closures (one door off) agree with the true ones nowhere, but a run of them can agree with
each other, so a group is accepted only when it is the largest set of mutually consistent
closures in the pool (exact maximum clique), has at least ``min_group`` members, its
current keyframes span at least ``min_span`` m of travel, and it is at least ``dominance``
times larger than the largest clique of the hypotheses that contradict it (a symmetric
corridor can offer two explanations of the same keyframes: then it waits).

Over a long chain the test's drift σ admits almost any cycle: a local loop 700 m after a
place match "agrees" with it whatever the match says. With ``informative`` on, a consistent
pair counts as support only when the test could have refused it: when one of its closures,
replaced by no correction at all (the current estimate's relative pose), would fail the
test with the other. Contradiction (who is a rival, who leaves the pool) stays the plain
test.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from pulslam.types import FloatArray, Pose, between, compose, inverse_pose


@dataclass(frozen=True)
class ClosureHypothesis:
    """A verified closure awaiting the consistency test.

    Attributes:
        keyframe: current keyframe ``j``.
        candidate: old keyframe ``i``.
        delta: ``(3,)`` measured pose of ``j`` in ``i``'s frame.
        covariance: ``(3, 3)`` its covariance.
        odometer: distance driven when ``j`` was made, m.
        source: how it was found (``place``, ``window``).
        score: the search's score (descriptor distance or correlative score).
        committed: already in the graph (a gated closure): it supports a group, it is not
            added again.
    """

    keyframe: int
    candidate: int
    delta: Pose
    covariance: FloatArray
    odometer: float
    source: str
    score: float
    committed: bool = False


@dataclass(frozen=True)
class ConsistencyModel:
    """Thresholds of the pairwise test (see the module doc)."""

    chi2: float = 11.34
    sigma_base: float = 0.1
    sigma_drift: float = 0.02
    theta_base: float = 0.02
    theta_drift: float = 0.001


def cycle_error(a: ClosureHypothesis, b: ClosureHypothesis, poses: FloatArray) -> Pose:
    """``(3,)`` the cycle ``z_a⁻¹ · T(i_a → i_b) · z_b · T(j_b → j_a)`` (identity = consistent)."""
    cand = between(poses[a.candidate], poses[b.candidate])
    cur = between(poses[b.keyframe], poses[a.keyframe])
    inv_a = inverse_pose(a.delta)
    e = compose(compose(compose(inv_a, cand), b.delta), cur)
    e[2] = math.remainder(float(e[2]), 2 * math.pi)
    return e


def _cycle_covariance(a: ClosureHypothesis, b: ClosureHypothesis, odometer: FloatArray,
                      model: ConsistencyModel) -> FloatArray:
    """``(3, 3)`` covariance of :func:`cycle_error`: both closures plus the chains' drift."""
    s = abs(float(odometer[a.candidate] - odometer[b.candidate])) + abs(a.odometer - b.odometer)
    sig_t = model.sigma_base + model.sigma_drift * s
    sig_th = model.theta_base + model.theta_drift * s
    return (np.asarray(a.covariance) + np.asarray(b.covariance)
            + np.diag([sig_t**2, sig_t**2, sig_th**2]))


def _mahalanobis2(e: Pose, cov: FloatArray) -> float:
    return float(e @ np.linalg.solve(cov, e))


def pair_chi2(a: ClosureHypothesis, b: ClosureHypothesis, poses: FloatArray,
              odometer: FloatArray, model: ConsistencyModel) -> float:
    """Squared Mahalanobis norm of :func:`cycle_error` (see the module doc)."""
    return _mahalanobis2(cycle_error(a, b, poses), _cycle_covariance(a, b, odometer, model))


def without_correction(h: ClosureHypothesis, poses: FloatArray) -> ClosureHypothesis:
    """``h`` measuring what the estimate already says (its correction replaced by none)."""
    return replace(h, delta=between(poses[h.candidate], poses[h.keyframe]))


def informative_pair(a: ClosureHypothesis, b: ClosureHypothesis, poses: FloatArray,
                     odometer: FloatArray, model: ConsistencyModel) -> bool:
    """Whether the pair test of ``a`` and ``b`` has power: it would refuse one of them
    replaced by no correction (:func:`without_correction`; its covariance is the pair's)."""
    cov = _cycle_covariance(a, b, odometer, model)
    return (_mahalanobis2(cycle_error(without_correction(a, poses), b, poses), cov) > model.chi2
            or _mahalanobis2(cycle_error(a, without_correction(b, poses), poses), cov)
            > model.chi2)


def maximum_clique(adjacent: FloatArray) -> list[int]:
    """Indices of a largest clique of the symmetric boolean matrix ``adjacent`` (exact).

    Bron–Kerbosch with pivoting; the pools it runs on hold a few dozen hypotheses.
    """
    adj = np.asarray(adjacent, dtype=bool)
    n = adj.shape[0]
    neighbours = [set(np.flatnonzero(adj[v]).tolist()) - {v} for v in range(n)]
    best: list[int] = []

    def expand(r: list[int], p: set[int], x: set[int]) -> None:
        nonlocal best
        if len(r) + len(p) <= len(best):
            return
        if not p:
            if len(r) > len(best):
                best = list(r)
            return
        pivot = max(p | x, key=lambda u: len(neighbours[u] & p))
        for v in list(p - neighbours[pivot]):
            expand([*r, v], p & neighbours[v], x & neighbours[v])
            p = p - {v}
            x = x | {v}

    expand([], set(range(n)), set())
    return sorted(best)


class ConsistencyPool:
    """Hypotheses of the last ``horizon`` m of travel; releases a consistent group.

    Args:
        model: the pairwise test.
        min_group: members a group needs.
        min_span: travel its current keyframes must span, m.
        horizon: hypotheses older (in travel of their current keyframe) are dropped, m.
        dominance: the group must be at least this many times larger than the largest
            clique of the hypotheses inconsistent with it (1: merely the largest).
        retrace_slack: with a value > 0, two hypotheses support each other only when they
            retrace one stretch: their old keyframes lie at most this many metres of travel
            farther apart than their current ones. Over a long chain the pairwise test
            admits almost anything (its drift σ grows with the travel between the two
            closures), so a local loop far from the revisited place would otherwise
            "confirm" a place match. ``0``: off.
        informative: consistent pairs support each other only when the test has power
            (:func:`informative_pair`); contradiction stays the plain test.
    """

    def __init__(self, model: ConsistencyModel, min_group: int, min_span: float,
                 horizon: float, dominance: float = 1.0, retrace_slack: float = 0.0,
                 informative: bool = False) -> None:
        self.model, self.min_group, self.min_span, self.horizon = (
            model, min_group, min_span, horizon)
        self.dominance, self.retrace_slack, self.informative = (
            dominance, retrace_slack, informative)
        self.pool: list[ClosureHypothesis] = []

    def expire(self, odometer: float) -> list[ClosureHypothesis]:
        """Drop (and return) hypotheses more than ``horizon`` m of travel old."""
        old = [h for h in self.pool if odometer - h.odometer > self.horizon]
        self.pool = [h for h in self.pool if odometer - h.odometer <= self.horizon]
        return old

    def clear(self) -> list[ClosureHypothesis]:
        """Empty the pool (after a closure moved the estimate); returns what it held."""
        out, self.pool = self.pool, []
        return out

    def _retrace(self, a: ClosureHypothesis, b: ClosureHypothesis,
                 odometer: FloatArray) -> bool:
        """Whether ``a`` and ``b`` retrace one stretch (always, with ``retrace_slack`` off)."""
        if self.retrace_slack <= 0.0:
            return True
        old = abs(float(odometer[a.candidate]) - float(odometer[b.candidate]))
        new = abs(float(odometer[a.keyframe]) - float(odometer[b.keyframe]))
        return old <= new + self.retrace_slack

    def waiting(self) -> bool:
        """Whether hypotheses not yet in the graph wait for their group."""
        return any(not h.committed for h in self.pool)

    def add(self, hypothesis: ClosureHypothesis, poses: FloatArray,
            odometer: FloatArray) -> tuple[list[ClosureHypothesis], list[ClosureHypothesis]]:
        """Add ``hypothesis``; returns ``(accepted group, rejected)``, both ``[]`` while waiting.

        When a group is released it leaves the pool with every hypothesis inconsistent with
        one of its members (returned as rejected, unless committed); the others stay. The
        accepted group holds only the members not committed yet.
        """
        self.pool.append(hypothesis)
        n = len(self.pool)
        if n < self.min_group:
            return [], []
        adj = np.eye(n, dtype=bool)  # consistent: the plain test
        support = np.eye(n, dtype=bool)  # consistent and, if asked, informative
        for a in range(n):
            for b in range(a + 1, n):
                ha, hb = self.pool[a], self.pool[b]
                ok = self._retrace(ha, hb, odometer) and pair_chi2(
                    ha, hb, poses, odometer, self.model) <= self.model.chi2
                adj[a, b] = adj[b, a] = ok
                support[a, b] = support[b, a] = ok and (
                    not self.informative
                    or informative_pair(ha, hb, poses, odometer, self.model))
        group = maximum_clique(support)
        if len(group) < self.min_group or all(self.pool[g].committed for g in group):
            return [], []
        span = [self.pool[g].odometer for g in group]
        if max(span) - min(span) < self.min_span:
            return [], []
        members = set(group)
        rivals = [k for k in range(n) if k not in members and not np.all(adj[k, group])]
        if rivals and len(group) < self.dominance * len(
                maximum_clique(support[np.ix_(rivals, rivals)])):
            return [], []  # another explanation has nearly as much support: wait
        rejected = [self.pool[k] for k in rivals if not self.pool[k].committed]
        accepted = [self.pool[g] for g in group if not self.pool[g].committed]
        self.pool = [h for k, h in enumerate(self.pool)
                     if k not in members and np.all(adj[k, group])]
        return accepted, rejected

"""A small wrapper over GTSAM iSAM2 for planar pose graphs.

Nodes are keyframe poses ``x_i`` (``gtsam.symbol('x', i)``, ``i`` = keyframe index ≥ 0) in the
world frame. Factors: a prior on the first pose, between factors (odometry and scan matching),
loop-closure between factors with an optional robust noise model. Only factors added since the
last :meth:`PoseGraph.update` are submitted to iSAM2.

Factorisation: iSAM2 starts with Cholesky. GTSAM 4.3's Cholesky refuses a clique whose
Hessian is too badly conditioned (condition number ≳ 1e8) with the same indeterminant-system
error as a truly singular one; a long exploration without loop closures gets there (tight
consecutive constraints, metres of absolute drift). :meth:`PoseGraph.update` then retries with
QR (which works on the Jacobian, so the condition number is not squared) and keeps QR from
then on. QR does not detect singular systems, so genuine ones are caught separately: before
solving, a new pose whose factors give no information on some axis (the summed information
of its pending factors is singular, e.g. an ``inf`` odometry variance) is refused; after a QR
solve each new pose's marginal covariance must be finite and below :data:`MAX_VARIANCE`.

Covariances follow GTSAM's Pose2 convention: ``(3, 3)`` in the local (right-perturbation)
tangent space, order ``x``, ``y``, ``theta`` (metres, radians). A between factor's covariance
is that of the measured relative pose ``x_i⁻¹ ⊕ x_j`` in the frame of that relative pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import gtsam
import numpy as np

from pulslam.errors import InvalidArgumentError, SlamError
from pulslam.types import FloatArray, Pose

MAX_VARIANCE = 1e8
"""Largest marginal variance (m², rad²) of a new pose accepted as determined (QR mode)."""


CHOLESKY_RETRY_EVERY = 100
"""Updates between Cholesky failures below which the second one goes straight to QR, and the
first interval (doubling) between attempts to return from QR to Cholesky."""


def key(i: int) -> int:
    """GTSAM key of keyframe ``i`` (symbol ``x``)."""
    return int(gtsam.symbol("x", int(i)))


@dataclass(frozen=True)
class Edge:
    """A relative-pose constraint as recorded for export (e.g. g2o ``EDGE_SE2``).

    Attributes:
        i, j: keyframe indices; the measurement is ``x_i⁻¹ ⊕ x_j``.
        delta: ``(3,)`` measured relative pose (x, y [m], theta [rad]).
        information: ``(3, 3)`` inverse of the measurement covariance (local tangent space).
        kind: ``"odometry"``, ``"match"`` or ``"loop"``.
    """

    i: int
    j: int
    delta: Pose
    information: FloatArray
    kind: str


def _pose2(p: Pose) -> gtsam.Pose2:
    return gtsam.Pose2(float(p[0]), float(p[1]), float(p[2]))


def _as_array(p: gtsam.Pose2) -> Pose:
    return np.array([p.x(), p.y(), p.theta()], dtype=np.float64)


def _check_covariance(cov: FloatArray, what: str) -> FloatArray:
    c = np.asarray(cov, dtype=np.float64)
    if c.shape != (3, 3) or not np.all(np.isfinite(c)):
        raise InvalidArgumentError(f"{what} covariance must be a finite 3×3 matrix, got {c!r}")
    c = 0.5 * (c + c.T)
    try:
        np.linalg.cholesky(c)
    except np.linalg.LinAlgError:
        raise InvalidArgumentError(f"{what} covariance is not positive definite: {c!r}") from None
    return c


def robust_noise(
    covariance: FloatArray, kernel: str | None, width: float = 1.0
) -> gtsam.noiseModel.Base:
    """Gaussian noise model of ``covariance``, wrapped in a robust m-estimator when asked.

    Args:
        covariance: ``(3, 3)`` positive definite.
        kernel: ``"cauchy"``, ``"huber"`` or ``None`` / ``"none"`` (plain Gaussian).
        width: the kernel's width in whitened (Mahalanobis) units.
    """
    base = gtsam.noiseModel.Gaussian.Covariance(covariance)
    if kernel in (None, "none"):
        return base
    if kernel == "cauchy":
        est = gtsam.noiseModel.mEstimator.Cauchy.Create(width)
    elif kernel == "huber":
        est = gtsam.noiseModel.mEstimator.Huber.Create(width)
    else:
        raise InvalidArgumentError(f"robust kernel must be cauchy, huber or none, got {kernel!r}")
    return gtsam.noiseModel.Robust.Create(est, base)


class PoseGraph:
    """Incremental planar pose graph (GTSAM iSAM2).

    Args:
        relinearize_threshold: iSAM2 relinearisation threshold (tangent-space step size).
        relinearize_skip: iSAM2 considers relinearising every this many updates.
        wildfire_threshold: iSAM2's back-substitution stops below a clique whose solution
            changed by less than this (GTSAM default 0.001).
        large_graph_nodes: once the live graph holds this many poses, iSAM2 is re-solved
            once (batch, O(n)) with ``large_thresholds`` and keeps them; 0 = never. Every
            relinearisation makes GTSAM search the whole Bayes tree for the cliques that
            hold the relinearised poses, and a closure's back-substitution reaches far, so
            on a large graph tight thresholds cost O(n) per update.
        large_thresholds: ``(relinearize_threshold, wildfire_threshold)`` of a large graph.
    """

    def __init__(self, relinearize_threshold: float = 0.01, relinearize_skip: int = 1,
                 wildfire_threshold: float = 0.001, large_graph_nodes: int = 0,
                 large_thresholds: tuple[float, float] = (0.05, 0.01)) -> None:
        self._relinearize_skip = relinearize_skip
        self._params, self._qr_params = self._isam_params(
            relinearize_threshold, relinearize_skip, wildfire_threshold)
        self._large_graph_nodes = large_graph_nodes
        self._large_thresholds = large_thresholds
        self._large = False  # switched to the large-graph thresholds
        self._next_large_try = 0  # update count of the next switch attempt
        self._qr = False  # switched on when a batch Cholesky re-solve fails too
        self._updates = 0  # successful updates so far
        self._last_cholesky_failure = -(10**9)  # update count at the last Cholesky failure
        self._next_cholesky_try = 0  # in QR mode: update count of the next return attempt
        self._cholesky_backoff = CHOLESKY_RETRY_EVERY
        self.cholesky_rebuilds = 0  # batch Cholesky re-solves (after a failure, or from QR)
        self._broken = False  # the rebuild failed too: only restart() helps
        self._first = 0  # index of the first node of the live graph (restart() moves it)
        self._history = np.zeros((0, 3))  # final estimates of the nodes before ``_first``
        self._isam = gtsam.ISAM2(self._params)
        self._graph = gtsam.NonlinearFactorGraph()  # committed factors
        self._initial = gtsam.Values()  # committed initial values
        self._pending_graph = gtsam.NonlinearFactorGraph()
        self._pending_values = gtsam.Values()
        self._pending_edges: list[Edge] = []
        self._pending_keys: list[int] = []
        self._pending_priors: list[tuple[int, FloatArray]] = []
        self._edges: list[Edge] = []
        self._n_nodes = 0
        self._cov_cache: dict[int, FloatArray] = {}

    @staticmethod
    def _isam_params(relinearize_threshold: float, relinearize_skip: int,
                     wildfire_threshold: float) -> tuple[gtsam.ISAM2Params, gtsam.ISAM2Params]:
        """iSAM2 parameters with Cholesky and with QR factorisation, otherwise equal."""
        pair = []
        for factorization in ("CHOLESKY", "QR"):
            params = gtsam.ISAM2Params()
            params.setRelinearizeThreshold(relinearize_threshold)
            params.relinearizeSkip = relinearize_skip
            # Check relinearisation only where the update touched the Bayes tree: keeps an
            # update's cost independent of the graph size.
            params.enablePartialRelinearizationCheck = True
            solver = gtsam.ISAM2GaussNewtonParams()
            solver.setWildfireThreshold(wildfire_threshold)
            params.setOptimizationParams(solver)
            params.setFactorization(factorization)
            pair.append(params)
        return pair[0], pair[1]

    # ------------------------------------------------------------------ building
    @property
    def n_nodes(self) -> int:
        """Number of committed poses (including those before :attr:`first_index`)."""
        return self._n_nodes

    @property
    def first_index(self) -> int:
        """First pose of the live graph: 0 unless :meth:`restart` started a new one."""
        return self._first

    @property
    def factorization(self) -> str:
        """``"CHOLESKY"``, or ``"QR"`` after a Cholesky failure (see the module docstring)."""
        return "QR" if self._qr else "CHOLESKY"

    @property
    def broken(self) -> bool:
        """``True`` when a failed update could not be undone; :meth:`restart` repairs it."""
        return self._broken

    @property
    def edges(self) -> list[Edge]:
        """Committed between constraints in insertion order (priors are not listed)."""
        return list(self._edges)

    def add_pose(self, i: int, initial: Pose) -> None:
        """Declare pose ``x_i`` with its initial guess; ``i`` must be the next index."""
        expected = self._n_nodes + len(self._pending_keys)
        if i != expected:
            raise InvalidArgumentError(f"pose indices must be consecutive: expected {expected}, "
                                       f"got {i}")
        p = np.asarray(initial, dtype=np.float64)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise InvalidArgumentError(f"initial pose must be 3 finite numbers, got {p!r}")
        self._pending_values.insert(key(i), _pose2(p))
        self._pending_keys.append(i)

    def add_prior(self, i: int, pose: Pose, covariance: FloatArray) -> None:
        """Prior factor on ``x_i`` (anchors the graph's gauge)."""
        cov = _check_covariance(covariance, "prior")
        self._pending_priors.append((i, np.linalg.inv(cov)))
        self._pending_graph.add(gtsam.PriorFactorPose2(
            key(i), _pose2(pose), gtsam.noiseModel.Gaussian.Covariance(cov)))

    def add_between(
        self,
        i: int,
        j: int,
        delta: Pose,
        covariance: FloatArray | None = None,
        *,
        information: FloatArray | None = None,
        kind: str = "odometry",
        robust: str | None = None,
        kernel_width: float = 1.0,
    ) -> None:
        """Between factor ``x_i⁻¹ ⊕ x_j = delta`` with a covariance (or an information matrix).

        An ``information`` matrix may be singular (a direction with no information); GTSAM
        then raises an indeterminant-system error in :meth:`update` if nothing else
        constrains that direction.
        """
        d = np.asarray(delta, dtype=np.float64)
        if d.shape != (3,) or not np.all(np.isfinite(d)):
            raise InvalidArgumentError(f"between delta must be 3 finite numbers, got {d!r}")
        if information is not None:
            info = 0.5 * (np.asarray(information, dtype=np.float64)
                          + np.asarray(information, dtype=np.float64).T)
            if info.shape != (3, 3) or not np.all(np.isfinite(info)):
                raise InvalidArgumentError(f"information must be a finite 3×3, got {info!r}")
            noise = gtsam.noiseModel.Gaussian.Information(info)
            if robust not in (None, "none"):
                noise = robust_noise(np.linalg.pinv(info), robust, kernel_width)
        else:
            if covariance is None:
                raise InvalidArgumentError("add_between needs a covariance or an information")
            cov = _check_covariance(covariance, f"{kind} factor")
            info = np.linalg.inv(cov)
            noise = robust_noise(cov, robust, kernel_width)
        self._pending_graph.add(gtsam.BetweenFactorPose2(key(i), key(j), _pose2(d), noise))
        self._pending_edges.append(Edge(i=i, j=j, delta=d.copy(), information=info, kind=kind))

    # ------------------------------------------------------------------ solving
    def update(self, extra_iterations: int = 0) -> None:
        """Submit the pending factors and poses to iSAM2.

        ``extra_iterations`` further iSAM2 updates follow, each forcing the relinearisation of
        every variable (a full Gauss–Newton step, O(n)): use them to converge tightly after a
        large change such as a loop closure; routine keyframe updates use none.

        A Cholesky failure is retried as a batch re-solve (O(n)), first with Cholesky — the
        incremental elimination of GTSAM 4.3 reports ill-conditioned but well-posed cliques as
        indeterminant where a fresh batch factorisation succeeds — and with QR if that fails
        too or Cholesky failed again within :data:`CHOLESKY_RETRY_EVERY` updates. In QR mode
        (several times slower per update) a batch Cholesky re-solve is tried every
        :data:`CHOLESKY_RETRY_EVERY` updates, the interval doubling after each failed try.

        Raises:
            SlamError: the system is indeterminant (or GTSAM failed otherwise). The pending
                factors and poses are discarded and the graph is rebuilt from the committed
                ones, so the caller can add replacement factors and call ``update`` again —
                unless that rebuild failed too (:attr:`broken`): then only :meth:`restart`
                makes the graph usable again.
        """
        if self._broken:
            self._discard_pending()
            raise SlamError("the pose graph is unusable after a failed rebuild; restart() it")
        blind = self._uninformed_pose()
        if blind is not None:
            # Nothing GTSAM would need to see: the committed graph is untouched.
            self._discard_pending()
            raise SlamError(f"iSAM2 update failed, pending factors dropped: pose x{blind} has "
                            f"no information on some axis (indeterminant system)")
        try:
            self._submit(self._isam, self._pending_graph, self._pending_values, extra_iterations)
            if self._qr and not self._determinate(self._isam, self._pending_keys):
                raise RuntimeError("QR solution leaves a new pose undetermined")
        except RuntimeError as err:
            if self._qr or not self._recover(extra_iterations):
                self._discard_pending()
                self._rebuild()
                raise SlamError(f"iSAM2 update failed, pending factors dropped: "
                                f"{' '.join(str(err).split()[:12])}") from err
        self._graph.push_back(self._pending_graph)
        self._initial.insert(self._pending_values)
        self._edges.extend(self._pending_edges)
        self._n_nodes += len(self._pending_keys)
        self._discard_pending()
        self._cov_cache.clear()
        self._updates += 1
        if self._qr and self._updates >= self._next_cholesky_try:
            self._try_cholesky_again()
        if (self._large_graph_nodes and not self._large
                and self._n_nodes - self._first >= self._large_graph_nodes
                and self._updates >= self._next_large_try):
            self._switch_to_large()

    @property
    def large(self) -> bool:
        """Whether iSAM2 runs with the large-graph thresholds (see ``large_graph_nodes``)."""
        return self._large

    def _switch_to_large(self) -> None:
        """Re-solve the committed graph with the large-graph thresholds; keep them if it works."""
        relinearize, wildfire = self._large_thresholds
        params, qr_params = self._isam_params(relinearize, self._relinearize_skip, wildfire)
        if self._batch(qr_params if self._qr else params, 0, pending=False):
            self._params, self._qr_params = params, qr_params
            self._large = True
            self._cov_cache.clear()
        else:
            self._next_large_try = self._updates + CHOLESKY_RETRY_EVERY

    def _recover(self, extra_iterations: int) -> bool:
        """After an incremental Cholesky failure: batch Cholesky, else QR (see ``update``)."""
        recent = self._updates - self._last_cholesky_failure < CHOLESKY_RETRY_EVERY
        self._last_cholesky_failure = self._updates
        if not recent and self._batch(self._params, extra_iterations, pending=True):
            self.cholesky_rebuilds += 1
            return True
        if self._batch(self._qr_params, extra_iterations, pending=True):
            self._qr = True
            self._cholesky_backoff = CHOLESKY_RETRY_EVERY
            self._next_cholesky_try = self._updates + self._cholesky_backoff
            return True
        return False

    def _try_cholesky_again(self) -> None:
        """QR mode: re-solve the committed graph with Cholesky; keep it if that works."""
        if self._batch(self._params, 0, pending=False):
            self._qr = False
            self.cholesky_rebuilds += 1
            self._cov_cache.clear()
            return
        self._cholesky_backoff *= 2
        self._next_cholesky_try = self._updates + self._cholesky_backoff

    def restart(self, i: int, pose: Pose, covariance: FloatArray, history: FloatArray) -> None:
        """Start a fresh graph at pose ``x_i`` with a prior ``N(pose, covariance)``.

        The recovery when the graph is :attr:`broken`: poses before ``i`` leave the graph
        (``history``, ``(i, 3)``, are their final estimates, still returned by
        :meth:`estimates`); ``i`` may re-use the newest committed index or be the next one.
        The committed edges stay in :attr:`edges` (export). Queries that need the factor graph
        (marginals, ``log_det_information``, ``error``) then cover poses ``i…`` only.

        Raises:
            SlamError: GTSAM failed on the one-node graph; the graph stays broken.
        """
        if not 0 <= i <= self._n_nodes:
            raise InvalidArgumentError(f"restart index {i} out of range [0, {self._n_nodes}]")
        hist = np.asarray(history, dtype=np.float64)
        if hist.shape != (i, 3) or not np.all(np.isfinite(hist)):
            raise InvalidArgumentError(f"history must be finite ({i}, 3), got {hist.shape}")
        cov = _check_covariance(covariance, "restart prior")
        self._discard_pending()
        self._broken = True  # until the new graph is in place
        self._first = self._n_nodes = i
        self._history = hist.copy()
        self._graph = gtsam.NonlinearFactorGraph()
        self._initial = gtsam.Values()
        self._cov_cache.clear()
        graph = gtsam.NonlinearFactorGraph()
        graph.add(gtsam.PriorFactorPose2(key(i), _pose2(pose),
                                         gtsam.noiseModel.Gaussian.Covariance(cov)))
        values = gtsam.Values()
        values.insert(key(i), _pose2(pose))
        isam = gtsam.ISAM2(self._qr_params if self._qr else self._params)
        try:
            self._submit(isam, graph, values, 0)
        except RuntimeError as err:
            raise SlamError(f"restarting the pose graph failed: {err}") from err
        self._isam = isam
        self._graph = graph
        self._initial = values
        self._n_nodes = i + 1
        self._broken = False

    def _submit(
        self, isam: gtsam.ISAM2, graph: gtsam.NonlinearFactorGraph, values: gtsam.Values,
        extra_iterations: int,
    ) -> None:
        """The one place that runs iSAM2 (raises GTSAM's ``RuntimeError``)."""
        isam.update(graph, values)
        if extra_iterations:
            forced = gtsam.ISAM2UpdateParams()
            forced.force_relinearize = True
            forced.forceFullSolve = True
            empty_graph, empty_values = gtsam.NonlinearFactorGraph(), gtsam.Values()
            for _ in range(extra_iterations):
                isam.update(empty_graph, empty_values, forced)

    def _uninformed_pose(self) -> int | None:
        """A new pose whose pending factors' summed information is singular, if any.

        Between-factor Jacobians are near ±(rotated) identity, so a zero-information axis
        of every factor touching a pose leaves the sum singular; weak second-order coupling
        through ``Pose2.Logmap`` would let QR "solve" such an axis with a huge variance.
        """
        for i in self._pending_keys:
            info = np.zeros((3, 3))
            for e in self._pending_edges:
                if i in (e.i, e.j):
                    info += e.information
            for k, prior in self._pending_priors:
                if k == i:
                    info += prior
            ev = np.linalg.eigvalsh(0.5 * (info + info.T))
            if ev[-1] <= 0 or ev[0] <= 1e-12 * ev[-1]:
                return i
        return None

    def _determinate(self, isam: gtsam.ISAM2, indices: list[int]) -> bool:
        """Whether each pose ``indices`` has a finite marginal covariance ≤ MAX_VARIANCE."""
        for i in indices:
            try:
                cov = np.asarray(isam.marginalCovariance(key(i)), dtype=np.float64)
            except RuntimeError:
                return False
            if not np.all(np.isfinite(cov)) or np.max(np.diag(cov)) > MAX_VARIANCE:
                return False
        return True

    def _current_values(self) -> gtsam.Values:
        """Committed poses at the current estimate (initial guesses if iSAM2 fails)."""
        values = gtsam.Values()
        try:
            current = self._isam.calculateEstimate()
        except RuntimeError:
            current = self._initial
        for i in range(self._first, self._n_nodes):
            k = key(i)
            src = current if current.exists(k) else self._initial
            values.insert(k, src.atPose2(k))
        return values

    def _batch(self, params: gtsam.ISAM2Params, extra_iterations: int, *, pending: bool) -> bool:
        """Re-solve the committed (and, with ``pending``, the pending) factors in a fresh
        iSAM2 with ``params``; keep it if GTSAM succeeds and every new pose is determinate."""
        graph = gtsam.NonlinearFactorGraph()
        graph.push_back(self._graph)
        values = self._current_values()
        if pending:
            graph.push_back(self._pending_graph)
            values.insert(self._pending_values)
        isam = gtsam.ISAM2(params)
        try:
            self._submit(isam, graph, values, extra_iterations)
        except RuntimeError:
            return False
        if pending and not self._determinate(isam, self._pending_keys):
            return False  # a genuinely indeterminant update: refuse it as Cholesky did
        self._isam = isam
        return True

    def _discard_pending(self) -> None:
        self._pending_graph = gtsam.NonlinearFactorGraph()
        self._pending_values = gtsam.Values()
        self._pending_edges = []
        self._pending_keys = []
        self._pending_priors = []

    def _rebuild(self) -> None:
        """A fresh iSAM2 from the committed factors (Cholesky → QR); else :attr:`broken`."""
        values = self._current_values()
        self._cov_cache.clear()
        for use_qr in (False, True) if not self._qr else (True,):
            isam = gtsam.ISAM2(self._qr_params if use_qr else self._params)
            try:
                if self._n_nodes > self._first:
                    self._submit(isam, self._graph, values, 0)
            except RuntimeError:
                continue
            self._isam, self._qr = isam, use_qr
            return
        self._broken = True

    # ------------------------------------------------------------------ queries
    def estimate(self, i: int) -> Pose:
        """Current estimate ``(3,)`` of ``x_i``."""
        self._check_key(i)
        return _as_array(self._isam.calculateEstimatePose2(key(i)))

    def estimates(self) -> FloatArray:
        """``(n_nodes, 3)`` current estimates of all committed poses, in index order.

        Poses before :attr:`first_index` are the estimates they had at :meth:`restart`.
        """
        if self._n_nodes == self._first:
            return self._history.copy()
        # extractPose2 lists the poses in key order, which is index order for symbol 'x'.
        live = gtsam.utilities.extractPose2(self._isam.calculateEstimate())
        return np.vstack((self._history, live[: self._n_nodes - self._first]))

    def marginal_covariance(self, i: int) -> FloatArray:
        """Full ``(3, 3)`` marginal covariance of ``x_i`` (local frame; cached until update)."""
        self._check_key(i)
        if i not in self._cov_cache:
            try:
                cov = np.asarray(self._isam.marginalCovariance(key(i)), dtype=np.float64)
            except RuntimeError as err:
                raise SlamError(f"marginal covariance of x{i} failed: {err}") from err
            self._cov_cache[i] = 0.5 * (cov + cov.T)
        return self._cov_cache[i].copy()

    def joint_marginal_covariance(self, indices: list[int]) -> FloatArray:
        """``(3k, 3k)`` joint marginal covariance of the poses ``indices`` (in that order)."""
        for i in indices:
            self._check_key(i)
        values = self._isam.calculateEstimate()
        marginals = gtsam.Marginals(self._graph, values)
        keys = gtsam.KeyVector([key(i) for i in indices])
        return np.asarray(marginals.jointMarginalCovariance(keys).fullMatrix(), dtype=np.float64)

    def pair_marginal_covariance(self, i: int, j: int) -> FloatArray:
        """``(6, 6)`` joint marginal covariance of ``(x_i, x_j)`` from iSAM2's Bayes tree.

        The incremental counterpart of :meth:`joint_marginal_covariance` (no batch solve).
        """
        self._check_key(i)
        self._check_key(j)
        try:
            joint = self._isam.jointMarginalCovariance(gtsam.KeyVector([key(i), key(j)]))
        except RuntimeError as err:
            raise SlamError(f"joint marginal of x{i}, x{j} failed: {err}") from err
        return np.asarray(joint.fullMatrix(), dtype=np.float64)

    def log_det_information(self) -> float:
        """``log det Λ`` of the whole graph's information matrix at the current estimate.

        The graph is linearised at the estimate and eliminated (multifrontal QR/Cholesky on a
        fill-reducing ordering); ``log det Λ = 2 Σ log |diag R|``. Nothing is inverted. Robust
        factors enter with their current weights.
        """
        if self._n_nodes == self._first:
            raise SlamError("the pose graph is empty")
        linear = self._graph.linearize(self._isam.calculateEstimate())
        bayes_tree = linear.eliminateMultifrontal()
        return 2.0 * float(bayes_tree.logDeterminant())

    def error(self) -> float:
        """Total nonlinear error ``½ Σ ‖r‖²_Σ`` of the committed graph at the estimate."""
        return float(self._graph.error(self._isam.calculateEstimate()))

    def _check_key(self, i: int) -> None:
        if not self._first <= i < self._n_nodes:
            raise InvalidArgumentError(f"pose index {i} out of range "
                                       f"[{self._first}, {self._n_nodes})")

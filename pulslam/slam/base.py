"""The SLAM backend protocol, its result type and the backend registry."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from pulslam.errors import SlamError, UnknownNameError
from pulslam.types import FloatArray, Odometry, Pose, Scan

if TYPE_CHECKING:
    from pulslam.slam.grid import OccupancyGrid


@dataclass(frozen=True)
class Estimate:
    """What a backend knows after one update.

    Attributes:
        pose: ``(3,) float64`` estimated pose ``(x, y, theta)`` in the world frame.
        covariance: ``(3, 3) float64`` marginal covariance of ``pose`` (x, y, theta order,
            expressed in the robot's local frame as GTSAM's Pose2 tangent space does).
        keyframe_id: index of the newest keyframe in the pose graph (−1 if the backend has none).
        is_keyframe: whether this update created a keyframe.
        loop_closures: accepted loop closures so far.
        rejected_loop_closures: loop-closure candidates rejected by verification so far.
        degraded: ``True`` when the backend fell back to odometry for this update (bad scan,
            diverging matcher, optimiser failure); see ``status``.
        status: short machine-readable reason for the current state (``"ok"``, ``"scan_invalid"``,
            ``"matcher_diverged"``, ``"optimizer_failed"``, …).
        extras: backend-specific numbers (matcher fitness, residual, timings).
    """

    pose: Pose
    covariance: FloatArray
    keyframe_id: int = -1
    is_keyframe: bool = False
    loop_closures: int = 0
    rejected_loop_closures: int = 0
    degraded: bool = False
    status: str = "ok"
    extras: dict[str, float] = field(default_factory=dict)


@runtime_checkable
class SlamBackend(Protocol):
    """A SLAM system consuming one scan and one odometry increment per step."""

    def reset(self, pose: Pose) -> Estimate:
        """Start a new session at ``pose`` (the world frame's anchor) and clear the map."""
        ...

    def update(self, scan: Scan, odometry: Odometry, true_pose: Pose | None = None) -> Estimate:
        """Consume the scan taken after moving by ``odometry`` and return the new estimate.

        ``true_pose`` is the simulator's ground truth; only the ``oracle`` backend uses it
        (and requires it), every other backend ignores it.
        """
        ...

    def trajectory(self) -> FloatArray:
        """``(K, 3) float64`` current best estimate of the pose at every update so far.

        Includes the pose given to :meth:`reset` as row 0. After a loop closure the rows of
        earlier updates move with their keyframes.
        """
        ...

    @property
    def grid(self) -> OccupancyGrid:
        """The occupancy grid built from the scans at the estimated poses."""
        ...

    def d_optimality(self) -> float:
        """D-optimality f(Σ) of the current pose covariance (Kiefer's definition)."""
        ...


BackendFactory = Callable[..., SlamBackend]

# Registry of backend factories; filled by ``@register_backend`` at import of
# ``pulslam.slam.backends``. It is a constant mapping of names to classes, not run state.
_BACKENDS: dict[str, BackendFactory] = {}


def register_backend(name: str) -> Callable[[BackendFactory], BackendFactory]:
    """Class decorator registering a backend factory under ``name``; refuses duplicates."""
    from pulslam.plugins import registering

    return registering(_BACKENDS, name, "SLAM backend")  # type: ignore[no-any-return]


def backend_names() -> list[str]:
    """Names of the built-in and registered backends and of installed plugins, sorted."""
    from pulslam.plugins import plugin_names

    _ensure_builtin_backends()
    return sorted(set(_BACKENDS) | set(plugin_names("backends")))


def make_backend(name: str, config: Any = None, **kwargs: Any) -> SlamBackend:
    """Build the backend registered as ``name`` from an optional config object.

    ``name`` is looked up among the built-in and ``@register_backend`` names, then among the
    installed plugins (entry-point group ``pulslam.backends``, :mod:`pulslam.plugins`).

    Args:
        name: a registered name (``gtsam``, ``odometry``, ``oracle``, a plugin's name, …).
        config: a :class:`pulslam.slam.config.SlamConfig` or ``None`` for the defaults.
        **kwargs: passed through to the factory (e.g. ``rng``).

    Raises:
        UnknownNameError: no backend has that name (the message lists built-in and plugin
            names).
        PluginError: the plugin declaring ``name`` cannot be imported.
    """
    _ensure_builtin_backends()
    factory = _BACKENDS.get(name) or _plugin_backend(name)
    if factory is None:
        from pulslam.plugins import known_names_message

        raise UnknownNameError(
            f"unknown SLAM backend {name!r}; {known_names_message('backends', list(_BACKENDS))}"
        )
    return factory(config=config, **kwargs)


def _plugin_backend(name: str) -> BackendFactory | None:
    from pulslam.plugins import plugin_factory

    return plugin_factory(  # type: ignore[no-any-return]
        _BACKENDS, "backends", name, "factory(config=None, **kwargs)")


_BUILTIN_BACKEND_MODULES = ("pulslam.slam.backends", "pulslam.slam.gtsam_backend")


def _ensure_builtin_backends() -> None:
    # Importing a module runs its @register_backend decorators exactly once.
    import importlib
    import importlib.util

    for module in _BUILTIN_BACKEND_MODULES:
        if importlib.util.find_spec(module) is not None:
            importlib.import_module(module)


def covariance_is_valid(cov: FloatArray) -> bool:
    """``True`` when ``cov`` is a finite, symmetric positive definite 3×3 matrix."""
    if cov.shape != (3, 3) or not np.all(np.isfinite(cov)):
        return False
    try:
        np.linalg.cholesky(0.5 * (cov + cov.T))
    except np.linalg.LinAlgError:
        return False
    return True


def contract_drive(
    world: str = "env1", n_steps: int = 30, seed: int = 0
) -> tuple[Pose, list[tuple[Scan, Odometry, Pose | None]]]:
    """A short simulated drive for :func:`check_backend`: ``(start, [(scan, odom, true), …])``.

    The robot starts at ``world``'s start pose and alternates straight runs and turns at the
    agent's speeds (0.2 m/s, 0.4 rad/s), seeded so the drive is the same every time.
    """
    from pulslam.sims import Simulator, load_world

    sim = Simulator(load_world(world), seed=seed)
    first = sim.reset()
    steps: list[tuple[Scan, Odometry, Pose | None]] = []
    for k in range(n_steps):
        step = sim.step(0.2, 0.0 if (k // 5) % 2 == 0 else 0.4)
        steps.append((step.scan, step.odometry, step.true_pose))
    return first.true_pose, steps


def check_backend(
    backend: Any,
    start: Pose | None = None,
    steps: list[tuple[Scan, Odometry, Pose | None]] | None = None,
) -> None:
    """Check that ``backend`` honours the :class:`SlamBackend` contract on a short drive.

    Resets at ``start`` (``(3,)`` world pose), feeds each ``(scan, odometry, true_pose)`` of
    ``steps`` (both default to :func:`contract_drive`: 30 simulated steps in ``env1``) and
    checks: the protocol's methods exist; every :class:`Estimate` has a finite
    ``(3,)`` pose with θ in (−π, π] and a valid ``(3, 3)`` covariance; ``d_optimality()``
    equals Kiefer's D-criterion of that covariance (rel. 1e-9); ``trajectory()`` has one row
    per reset/update, row 0 = ``start`` (to 1e-6 m/rad) and the last row = the latest pose;
    the grid is empty after reset and knows some area once a scan with returns was given;
    a second reset empties grid and trajectory again.

    Raises:
        SlamError: listing every violation found.
    """
    from pulslam.slam.uncertainty import d_optimality

    problems: list[str] = []

    def check_estimate(est: Any, where: str) -> bool:
        if not isinstance(est, Estimate):
            problems.append(f"{where}: returned {type(est).__name__}, not Estimate")
            return False
        pose = np.asarray(est.pose)
        if pose.shape != (3,) or not np.all(np.isfinite(pose)):
            problems.append(f"{where}: pose {est.pose!r} is not a finite (3,) array")
            return False
        if not (-np.pi < pose[2] <= np.pi):
            problems.append(f"{where}: theta {pose[2]} not in (-pi, pi]")
        if not covariance_is_valid(np.asarray(est.covariance, dtype=np.float64)):
            problems.append(f"{where}: covariance is not a finite SPD 3x3 matrix")
            return False
        d = backend.d_optimality()
        ref = d_optimality(est.covariance)
        if not abs(d - ref) <= 1e-9 * abs(ref):
            problems.append(f"{where}: d_optimality() = {d}, but D-opt of covariance = {ref}")
        return True

    if not isinstance(backend, SlamBackend):
        raise SlamError(f"{type(backend).__name__} lacks SlamBackend methods")
    if start is None or steps is None:
        if start is not None or steps is not None:
            from pulslam.errors import InvalidArgumentError

            raise InvalidArgumentError("check_backend: give both start and steps, or neither")
        start, steps = contract_drive()
    start = np.asarray(start, dtype=np.float64)
    for round_ in range(2):
        est = backend.reset(start)
        check_estimate(est, f"reset #{round_}")
        traj = np.asarray(backend.trajectory())
        if traj.shape != (1, 3) or not np.allclose(traj[0], start, atol=1e-6):
            problems.append(f"reset #{round_}: trajectory() is {traj.tolist()}, not [start]")
        if backend.grid.known_area != 0.0:
            problems.append(f"reset #{round_}: grid knows {backend.grid.known_area} m², not 0")
        if round_ == 1:
            break
        had_returns = False
        for k, (scan, odometry, true_pose) in enumerate(steps):
            est = backend.update(scan, odometry, true_pose)
            if not check_estimate(est, f"update {k}"):
                continue
            had_returns = had_returns or scan.points().shape[0] > 0
            traj = np.asarray(backend.trajectory())
            if traj.shape != (k + 2, 3):
                problems.append(f"update {k}: trajectory() shape {traj.shape}, not ({k + 2}, 3)")
            elif not np.allclose(traj[-1], est.pose, atol=1e-9):
                problems.append(f"update {k}: trajectory()[-1] {traj[-1]} != pose {est.pose}")
        if had_returns and not backend.grid.known_area > 0.0:
            problems.append("after the updates the grid knows no area")
    if problems:
        name = type(backend).__name__
        raise SlamError(f"{name} breaks the SlamBackend contract: " + "; ".join(problems))

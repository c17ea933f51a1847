"""``example-deadreckoning``: pose from odometry alone, covariance growing with distance.

It subclasses :class:`pulslam.slam.backends.GridBackend`, which owns the occupancy grid, the
trajectory and the caching of D-optimality; a backend only says where each scan was taken and
how uncertain that pose is (``_start`` and ``_step``). ``pulslam.slam.base.check_backend``
checks the result against the ``SlamBackend`` contract.
"""

from __future__ import annotations

import numpy as np

from pulslam.slam.backends import GridBackend
from pulslam.slam.base import Estimate
from pulslam.types import Odometry, Pose, Scan, compose


class DeadReckoningBackend(GridBackend):
    """Integrates odometry increments; σ² grows by ``growth`` per metre (and per radian).

    Built as ``DeadReckoningBackend(config=None, rng=None)``, the factory signature every
    backend plugin must accept (``config`` is the run's :class:`pulslam.slam.config.SlamConfig`).
    """

    growth = 1e-3

    def _start(self, pose: Pose) -> np.ndarray:
        self._pose = np.asarray(pose, dtype=np.float64).copy()
        self._cov = np.diag([1e-6, 1e-6, 1e-8])
        return self._cov.copy()

    def _step(self, scan: Scan, odometry: Odometry, true_pose: Pose | None = None) -> Estimate:
        delta = np.asarray(odometry.delta, dtype=np.float64)
        if not np.all(np.isfinite(delta)):
            return Estimate(pose=self._pose.copy(), covariance=self._cov.copy(),
                            degraded=True, status="odometry_invalid")
        self._pose = compose(self._pose, delta)
        moved = float(np.hypot(delta[0], delta[1])) + abs(float(delta[2]))
        self._cov = self._cov + self.growth * moved * np.eye(3)
        return Estimate(pose=self._pose.copy(), covariance=self._cov.copy())

"""The fused per-step kernel: motion + collision + odometry noise + lidar scan in one call.

:class:`~pulslam.sims.Simulator` calls this once per step so the Python overhead of a step is
one numba dispatch; the pieces are the tested kernels of :mod:`pulslam.sims.robot`,
:mod:`pulslam.sims.lidar` and :mod:`pulslam.sims.raycast`.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from pulslam.sims.lidar import simulate_scan
from pulslam.sims.robot import arc_pose, move, odometry_sample, relative_motion

# Layout of the float64 parameter vector ``params`` of :func:`sim_step`.
P_ORIGIN_X, P_ORIGIN_Y, P_RES, P_DT, P_RADIUS, P_TOL = 0, 1, 2, 3, 4, 5
P_A1, P_A2, P_A3, P_A4, P_MINVAR = 6, 7, 8, 9, 10
P_RMIN, P_RMAX, P_KIND, P_NEAR_SIGMA, P_NEAR_RANGE, P_FRACTION, P_SIGMA, P_BELOW = (
    11, 12, 13, 14, 15, 16, 17, 18)
N_PARAMS = 19


@numba.njit(cache=True)
def sim_step(safe: NDArray[np.float32], params: NDArray[np.float64],
             pose: NDArray[np.float64], v: float, omega: float, keep: float,
             slipping: bool, normals: NDArray[np.float64], row: int,
             cos_beam: NDArray[np.float64], sin_beam: NDArray[np.float64],
             ranges: NDArray[np.float64], delta: NDArray[np.float64],
             cov: NDArray[np.float64]) -> bool:
    """Advance one step in place and return ``collided``.

    Args:
        safe: ``(H, W) float32`` clearance field of the world.
        params: ``(N_PARAMS,)`` see the ``P_*`` indices.
        pose: ``(3,)`` world pose ``(x, y, θ)``; overwritten with the new pose.
        v, omega: clipped commands, m/s and rad/s.
        keep: fraction of the command the robot really moves (< 1 while slipping).
        slipping: encoders report the full command (wheels spin) instead of the true motion.
        normals: ``(B, 3 + N)`` standard normal draws; row ``row`` is used (3 for odometry,
            N for the beams).
        cos_beam, sin_beam: ``(N,)`` beam directions in the robot frame.
        ranges: ``(N,)`` out, metres. delta: ``(3,)`` out, odometry. cov: ``(3, 3)`` out.
    """
    ox = params[P_ORIGIN_X]
    oy = params[P_ORIGIN_Y]
    res = params[P_RES]
    dt = params[P_DT]
    x0, y0, th0 = pose[0], pose[1], pose[2]
    x1, y1, th1, collided = move(safe, ox, oy, res, x0, y0, th0, v * keep, omega * keep, dt,
                                 params[P_RADIUS], params[P_TOL])
    if slipping and not collided:
        ex, ey, eth = arc_pose(0.0, 0.0, 0.0, v, omega, dt)
    else:
        ex, ey, eth = relative_motion(x0, y0, th0, x1, y1, th1)
    nrm = normals[row]
    odometry_sample(ex, ey, eth, params[P_A1], params[P_A2], params[P_A3], params[P_A4],
                    nrm[0], nrm[1], nrm[2], params[P_MINVAR], delta, cov)
    pose[0] = x1
    pose[1] = y1
    pose[2] = th1
    simulate_scan(safe, ox, oy, res, x1, y1, th1, cos_beam, sin_beam, params[P_RMIN],
                  params[P_RMAX], int(params[P_KIND]), params[P_NEAR_SIGMA],
                  params[P_NEAR_RANGE], params[P_FRACTION], params[P_SIGMA], nrm[3:],
                  params[P_BELOW], ranges)
    return collided

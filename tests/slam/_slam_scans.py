"""Hand-made planar geometry for the SLAM tests: exact ray casting against line segments.

Worlds are ``(S, 4)`` arrays of segments ``(x0, y0, x1, y1)`` in metres, world frame.
"""

from __future__ import annotations

import numpy as np

from pulslam.types import FloatArray, Pose, Scan


def box(x0: float, y0: float, x1: float, y1: float) -> FloatArray:
    """The four walls of an axis-aligned rectangle."""
    return np.array(
        [[x0, y0, x1, y0], [x1, y0, x1, y1], [x1, y1, x0, y1], [x0, y1, x0, y0]], dtype=float
    )


def room() -> FloatArray:
    """An irregular 8 m × 6 m room with a pillar and an alcove (well-constrained geometry)."""
    walls = box(0.0, 0.0, 8.0, 6.0)
    pillar = box(3.0, 2.0, 3.6, 2.5)
    extra = np.array([[6.0, 6.0, 6.0, 4.5], [6.0, 4.5, 7.0, 4.2], [1.0, 0.0, 1.5, 1.2],
                      [1.5, 1.2, 2.2, 0.0]])
    return np.vstack((walls, pillar, extra))


def corridor(length: float = 40.0, width: float = 2.0) -> FloatArray:
    """Two parallel walls along x (y = 0 and y = width), ``length`` long, centred on x = 0."""
    h = 0.5 * length
    return np.array([[-h, 0.0, h, 0.0], [-h, width, h, width]], dtype=float)


def cast(
    segments: FloatArray,
    pose: Pose,
    *,
    n_beams: int = 360,
    fov: float = 2 * np.pi,
    range_min: float = 0.12,
    range_max: float = 3.5,
    noise: float = 0.0,
    rng: np.random.Generator | None = None,
    time: float = 0.0,
) -> Scan:
    """Exact ranges from ``pose`` to the nearest segment (``inf`` beyond ``range_max``)."""
    if fov >= 2 * np.pi - 1e-9:
        angles = np.arange(n_beams) * (2 * np.pi / n_beams)
    else:
        angles = -0.5 * fov + np.arange(n_beams) * (fov / (n_beams - 1))
    world = angles + pose[2]
    d = np.column_stack((np.cos(world), np.sin(world)))  # (N, 2)
    p = segments[:, :2]
    e = segments[:, 2:] - p  # (S, 2)
    o = np.asarray(pose[:2])
    # Solve o + t d = p + u e for t, u.
    denom = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]
    w = p[None, :, :] - o
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[..., 0] * e[None, :, 1] - w[..., 1] * e[None, :, 0]) / denom
        u = (w[..., 0] * d[:, None, 1] - w[..., 1] * d[:, None, 0]) / denom
    hit = (np.abs(denom) > 1e-12) & (t > 0) & (u >= 0) & (u <= 1)
    t = np.where(hit, t, np.inf)
    r = t.min(axis=1)
    if noise > 0:
        gen = rng if rng is not None else np.random.default_rng(0)
        r = r + gen.normal(0.0, noise, size=r.shape)
    r = np.where((r < range_min) | (r > range_max), np.inf, r)
    return Scan(ranges=r, angles=angles, time=time, range_min=range_min, range_max=range_max)

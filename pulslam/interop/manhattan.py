"""A seeded Manhattan-world pose-graph generator (in the style of Olson's M3500).

The robot lives on a square grid of ``grid_size × grid_size`` cells ``step`` metres apart
and only ever heads along the axes. Each step it keeps its heading or (with
``turn_probability``) turns ±90°, then moves one cell; at the border it turns towards the
inside. Odometry edges ``k → k+1`` measure the true relative pose plus Gaussian noise
``N(0, diag(sigmas²))``; when the robot is back on a cell it visited at least ``min_gap``
steps earlier, a loop-closure edge to one of those earlier poses (chosen at random) is added
with ``loop_probability``, with the same noise. A fraction ``outlier_fraction`` of the loop
closures is replaced by a random wrong measurement (for testing robust kernels). The initial
guess of the graph is the dead-reckoned noisy odometry, as a real front end would give.

Everything comes from one ``numpy.random.Generator(PCG64(seed))``: the same seed gives the
same graph, bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pulslam.errors import InvalidArgumentError
from pulslam.interop.g2o import IntArray, PoseGraph2D
from pulslam.types import FloatArray, between, compose

_HEADINGS = np.array([0.0, np.pi / 2, np.pi, -np.pi / 2])
_DIRS = np.array([[1, 0], [0, 1], [-1, 0], [0, -1]], dtype=np.int64)


@dataclass(frozen=True)
class ManhattanDataset:
    """A generated graph with its ground truth.

    Attributes:
        graph: the pose graph; ``graph.poses`` is the dead-reckoned initial guess.
        truth: ``(N, 3) float64`` true poses (world frame, metres / radians), rows as
            ``graph.ids``.
        outliers: ``(K,) int64`` indices into ``graph.edges`` of the wrong loop closures.
    """

    graph: PoseGraph2D
    truth: FloatArray
    outliers: IntArray

    @property
    def n_loop_closures(self) -> int:
        """Number of loop-closure (non-odometry) edges, outliers included."""
        return self.graph.n_edges - (self.graph.n_vertices - 1)


def generate_manhattan(
    n_poses: int = 3500,
    seed: int = 0,
    *,
    grid_size: int = 20,
    step: float = 1.0,
    turn_probability: float = 0.3,
    sigmas: tuple[float, float, float] = (0.05, 0.05, 0.01),
    loop_probability: float = 0.6,
    min_gap: int = 10,
    outlier_fraction: float = 0.0,
) -> ManhattanDataset:
    """Generate a Manhattan-world pose graph.

    Args:
        n_poses: number of poses (vertices), ≥ 2.
        seed: seed of the random generator.
        grid_size: cells per side of the square world.
        step: metres between neighbouring cells (and per step).
        turn_probability: chance of a ±90° turn before each step.
        sigmas: standard deviations ``(x [m], y [m], theta [rad])`` of every measurement;
            the information matrices are ``diag(1 / sigmas²)``.
        loop_probability: chance of a loop closure on a revisited cell.
        min_gap: a loop closure links poses at least this many steps apart.
        outlier_fraction: fraction of loop closures replaced by random measurements.
    """
    if n_poses < 2:
        raise InvalidArgumentError(f"n_poses {n_poses}: need at least 2")
    if grid_size < 2 or step <= 0:
        raise InvalidArgumentError(f"grid_size {grid_size} must be ≥ 2 and step {step} > 0")
    sig = np.asarray(sigmas, dtype=np.float64)
    if sig.shape != (3,) or np.any(sig <= 0):
        raise InvalidArgumentError(f"sigmas {sigmas!r}: three positive numbers")
    for name, p in (("turn_probability", turn_probability),
                    ("loop_probability", loop_probability),
                    ("outlier_fraction", outlier_fraction)):
        if not 0.0 <= p <= 1.0:
            raise InvalidArgumentError(f"{name} {p}: must be in [0, 1]")
    rng = np.random.default_rng(seed)

    cells = np.empty((n_poses, 2), dtype=np.int64)
    heading = np.empty(n_poses, dtype=np.int64)
    cells[0] = (grid_size // 2, grid_size // 2)
    heading[0] = 0
    for k in range(1, n_poses):
        h = int(heading[k - 1])
        if rng.random() < turn_probability:
            h = (h + (1 if rng.random() < 0.5 else 3)) % 4
        # at the border, turn left, right or around until the next cell is inside
        for turn in (0, 1, 3, 2):
            cand = (h + turn) % 4
            nxt = cells[k - 1] + _DIRS[cand]
            if np.all((nxt >= 0) & (nxt < grid_size)):
                h = cand
                break
        heading[k] = h
        cells[k] = cells[k - 1] + _DIRS[h]
    truth = np.column_stack((cells * step, _HEADINGS[heading])).astype(np.float64)

    info = np.diag(1.0 / sig**2)
    edges: list[tuple[int, int]] = []
    meas: list[FloatArray] = []
    outliers: list[int] = []
    for k in range(1, n_poses):
        edges.append((k - 1, k))
        meas.append(between(truth[k - 1], truth[k]) + rng.normal(0.0, sig))
    visits: dict[tuple[int, int], list[int]] = {}
    for k in range(n_poses):
        key = (int(cells[k, 0]), int(cells[k, 1]))
        earlier = [j for j in visits.get(key, []) if k - j >= min_gap]
        if earlier and rng.random() < loop_probability:
            j = earlier[int(rng.integers(len(earlier)))]
            if rng.random() < outlier_fraction:
                z = np.array([rng.uniform(-3, 3) * step, rng.uniform(-3, 3) * step,
                              rng.uniform(-np.pi, np.pi)])
                outliers.append(len(edges))
            else:
                z = between(truth[j], truth[k]) + rng.normal(0.0, sig)
            edges.append((j, k))
            meas.append(z)
        visits.setdefault(key, []).append(k)

    z_arr = np.asarray(meas, dtype=np.float64)
    z_arr[:, 2] = np.pi - np.mod(np.pi - z_arr[:, 2], 2.0 * np.pi)
    initial = np.empty_like(truth)
    initial[0] = truth[0]
    for k in range(1, n_poses):
        initial[k] = compose(initial[k - 1], z_arr[k - 1])
    graph = PoseGraph2D.from_arrays(initial, edges, z_arr, info)
    return ManhattanDataset(graph, truth, np.asarray(outliers, dtype=np.int64))


def absolute_trajectory_error(estimate: FloatArray, truth: FloatArray) -> float:
    """RMS position error, metres, of ``estimate`` vs ``truth`` (both ``(N, 3)``, same anchor).

    No alignment: the generator anchors pose 0 at the truth and the optimiser holds it.
    """
    d = np.asarray(estimate)[:, :2] - np.asarray(truth)[:, :2]
    return float(np.sqrt(np.mean(np.sum(d * d, axis=1))))

"""Writing g2o planar pose-graph files (see :mod:`pulslam.interop.g2o`)."""

from __future__ import annotations

import os
from pathlib import Path

from pulslam.atomic import write_text
from pulslam.interop.g2o_graph import IntArray, PoseGraph2D, information_to_upper
from pulslam.types import FloatArray


def format_g2o(graph: PoseGraph2D) -> str:
    """The g2o text of ``graph`` (vertices, FIX, edges), numbers with 17 significant digits."""

    def num(v: float) -> str:
        return format(float(v), ".17g")

    lines = []
    for vid, p in zip(graph.ids.tolist(), graph.poses, strict=True):
        lines.append(f"VERTEX_SE2 {vid} {num(p[0])} {num(p[1])} {num(p[2])}")
    if graph.fixed:
        lines.append("FIX " + " ".join(str(v) for v in graph.fixed))
    for (i, j), z, info in zip(graph.edges.tolist(), graph.measurements, graph.information,
                               strict=True):
        upper = " ".join(num(v) for v in information_to_upper(info))
        lines.append(f"EDGE_SE2 {i} {j} {num(z[0])} {num(z[1])} {num(z[2])} {upper}")
    return "\n".join(lines) + "\n"


def write_g2o(path: str | os.PathLike[str], graph: PoseGraph2D) -> Path:
    """Atomically write ``graph`` as a g2o file and return its path."""
    write_text(path, format_g2o(graph))
    return Path(path)


def write_g2o_arrays(
    path: str | os.PathLike[str],
    poses: FloatArray,
    edges: IntArray | list[tuple[int, int]],
    measurements: FloatArray,
    information: FloatArray,
) -> Path:
    """Write a g2o file from plain arrays (see :meth:`PoseGraph2D.from_arrays`)."""
    return write_g2o(path, PoseGraph2D.from_arrays(poses, edges, measurements, information))

"""Planning on the SLAM occupancy grid, in one import: costmap, search, path following.

The pieces live in three modules, each usable alone with plain typed arguments:

* :mod:`pulslam.explore.costmap`: :class:`Costmap`, :func:`build_costmap`,
  :func:`brushfire`, :func:`nearest_traversable`, :func:`disk_offsets`,
  :func:`path_hits_obstacle`;
* :mod:`pulslam.explore.search`: :func:`dijkstra_field` / :class:`DistanceField`,
  :func:`astar`, :func:`path_cost`;
* :mod:`pulslam.explore.pursuit`: :func:`line_cells`, :func:`smooth_path`,
  :class:`PurePursuit`, :func:`scan_blocks_forward`.

The explorers' plan, follow and replan loop is :class:`pulslam.explore.base.GoalExplorer`.
"""

from __future__ import annotations

from pulslam.explore.costmap import (
    BoolArray,
    Costmap,
    IntArray,
    brushfire,
    build_costmap,
    disk_offsets,
    nearest_traversable,
    path_hits_obstacle,
)
from pulslam.explore.pursuit import PurePursuit, line_cells, scan_blocks_forward, smooth_path
from pulslam.explore.search import DistanceField, astar, dijkstra_field, path_cost

__all__ = [
    "BoolArray",
    "Costmap",
    "DistanceField",
    "IntArray",
    "PurePursuit",
    "astar",
    "brushfire",
    "build_costmap",
    "dijkstra_field",
    "disk_offsets",
    "line_cells",
    "nearest_traversable",
    "path_cost",
    "path_hits_obstacle",
    "scan_blocks_forward",
    "smooth_path",
]

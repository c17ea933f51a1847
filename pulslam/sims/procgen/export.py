"""Write any world as a file that loads back to the same raster: world YAML or ROS map.

The world YAML form lists the blocked cells as boxes (runs of blocked cells merged into
rectangles), with bounds chosen so that ``load_world`` rebuilds the raster cell for cell;
the ROS form is ``formats.save_ros_map`` (PGM + map_server YAML).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pulslam.errors import InvalidArgumentError, WorldError
from pulslam.sims.world import World

FORMATS = ("yaml", "ros")
"""Formats :func:`save_world` writes."""


def blocked_rectangles(occupancy: NDArray[np.bool_]) -> list[tuple[int, int, int, int]]:
    """Rectangles ``(r0, c0, r1, c1)`` (half-open cells) whose union is exactly the blocked
    cells: each row's runs, merged with identical runs of the rows below."""
    occ = np.asarray(occupancy, dtype=bool)
    padded = np.pad(occ, ((0, 0), (1, 1))).astype(np.int8)
    edges = np.diff(padded, axis=1)
    open_runs: dict[tuple[int, int], int] = {}  # (c0, c1) → first row
    done: list[tuple[int, int, int, int]] = []
    for row in range(occ.shape[0]):
        starts = np.flatnonzero(edges[row] == 1)
        stops = np.flatnonzero(edges[row] == -1)
        runs = set(zip(starts.tolist(), stops.tolist(), strict=True))
        for run in sorted(open_runs):
            if run not in runs:
                done.append((open_runs.pop(run), run[0], row, run[1]))
        for run in sorted(runs):
            open_runs.setdefault(run, row)
    for run in sorted(open_runs):
        done.append((open_runs[run], run[0], occ.shape[0], run[1]))
    return sorted(done)


def world_yaml_data(world: World) -> dict[str, Any]:
    """A world YAML mapping (see ``docs/worlds.md``) that rasterises to ``world``'s raster.

    The outer walls of a world YAML are drawn one cell inside the raster border; the
    raster must therefore have a blocked border of at least two cells, which every
    generated world has.

    Raises:
        WorldError: the raster's two outermost cell rings are not all blocked.
    """
    occ = world.occupancy
    ring = np.ones_like(occ)
    ring[2:-2, 2:-2] = False
    if not occ[ring].all():
        raise WorldError(f"{world.name}: the world YAML form needs a blocked border of two "
                         "cells; write it as a ROS map instead")
    res = float(world.resolution)
    ox, oy = float(world.origin[0]), float(world.origin[1])
    h, w = occ.shape
    boxes = []
    for r0, c0, r1, c1 in blocked_rectangles(occ):
        boxes.append({"center": [ox + (c0 + c1) / 2 * res, oy + (r0 + r1) / 2 * res],
                      "size": [(c1 - c0) * res, (r1 - r0) * res]})
    pad = 2 * res  # the loader's margin (wall thickness + one cell) with walls of one cell
    return {
        "name": world.name,
        "description": world.description,
        "resolution": res,
        "bounds": {"xmin": ox + pad, "ymin": oy + pad, "xmax": ox + (w * res) - pad,
                   "ymax": oy + (h * res) - pad, "wall_thickness": res},
        "boxes": boxes,
        "starts": [[float(v) for v in pose] for pose in world.start_poses],
        "t_max": float(world.t_max),
        "area_env": float(world.area_env),
    }


def save_world(world: World, stem: str | Path, fmt: str = "yaml") -> list[Path]:
    """Write ``world`` as ``stem.yaml`` (world YAML) or ``stem.pgm`` + ``stem.yaml`` (ROS
    map), atomically; returns the files written."""
    import yaml

    from pulslam.atomic import write_text
    from pulslam.sims.formats import save_ros_map

    if fmt not in FORMATS:
        raise InvalidArgumentError(f"format {fmt!r}: expected one of {', '.join(FORMATS)}")
    stem = Path(stem)
    if fmt == "ros":
        return list(save_ros_map(world, stem))
    path = stem.with_name(stem.name + ".yaml")
    write_text(path, yaml.safe_dump(world_yaml_data(world), sort_keys=False,
                                    allow_unicode=True, default_flow_style=None))
    return [path]

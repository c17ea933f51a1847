"""``pulslam worlds`` (list the built-in worlds) and ``pulslam show WORLD --out FILE.png``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from pulslam.commands._common import parse_start
from pulslam.errors import InvalidArgumentError


def worlds() -> None:
    """List the built-in worlds: name, free area, size, T_max and description."""
    from rich.console import Console
    from rich.table import Table

    from pulslam.sims import list_worlds, load_world

    table = Table(title="pulslam built-in worlds")
    for column, justify in (("name", "left"), ("free area m²", "right"),
                            ("size m", "right"), ("cell m", "right"),
                            ("T_max s", "right"), ("description", "left")):
        table.add_column(column, justify=justify)  # type: ignore[arg-type]
    for name in list_worlds():
        w = load_world(name)
        width, height = w.size
        table.add_row(name, f"{w.free_area:.1f}", f"{width:.1f} × {height:.1f}",
                      f"{w.resolution:g}", f"{w.t_max:g}", w.description)
    Console(width=140).print(table)


SHOW_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg")
"""Image types ``show`` writes; the suffix chooses the format, so bytes match the name."""


def show(
    world: Annotated[str, typer.Argument(help="built-in world name or a world/map file")],
    out: Annotated[Path, typer.Option("--out", help="image to write (.png, .pdf, .svg, .jpg)")],
    resolution: Annotated[float | None, typer.Option(
        "--resolution", help="m per pixel, for a plain map image")] = None,
    start: Annotated[str | None, typer.Option(
        "--start", help="mark this start pose x,y,theta (m, m, rad) instead")] = None,
    force: Annotated[bool, typer.Option("--force", help="overwrite an existing --out")] = False,
) -> None:
    """Draw a world: its raster, free region, start poses and a scale bar."""
    from pulslam.errors import ResultsError
    from pulslam.outputs import check_output_file
    from pulslam.plots.worlds import plot_world
    from pulslam.sims import load_world

    w = load_world(world, resolution=resolution)
    pose = parse_start(start)
    if pose is not None and not w.is_free_pose(pose[0], pose[1]):
        raise InvalidArgumentError(f"--start {start!r} puts the robot inside an obstacle or off "
                                   f"the map of world {w.name!r}")
    inputs = [p for p in (Path(world), Path(w.source) if w.source else None, *_map_images(w))
              if p is not None and p.is_file()]
    try:
        check_output_file(out, force, inputs=inputs, suffixes=SHOW_SUFFIXES)
    except ResultsError as err:
        raise ResultsError(f"--out {err}".replace("overwrite with force", "pass --force to "
                                                  "overwrite")) from None
    plot_world(w, out, starts=None if pose is None else pose[None, :])
    typer.echo(f"wrote {out} ({w.name}: free area {w.free_area:.1f} m²)")


def _map_images(world: object) -> list[Path]:
    """The image a ROS map YAML names (``image:``), which ``show`` must not overwrite."""
    from pulslam.yamlio import load_yaml_file

    source = str(getattr(world, "source", "") or "")
    if not source.endswith((".yaml", ".yml")):
        return []
    data = load_yaml_file(source)
    image = data.get("image") if isinstance(data, dict) else None
    return [Path(source).parent / image] if isinstance(image, str) else []


def register(app: typer.Typer) -> None:
    """Add the ``worlds`` and ``show`` commands to ``app``."""
    app.command("worlds")(worlds)
    app.command("show")(show)

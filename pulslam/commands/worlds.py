"""``pulslam worlds`` (list the built-in worlds), ``pulslam worlds generate`` (write
procedural worlds as files) and ``pulslam show WORLD --out FILE.png``."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from pulslam.commands._common import parse_start
from pulslam.errors import InvalidArgumentError

worlds_app = typer.Typer(
    help="List the built-in worlds, or write generated ones as files (worlds generate).",
    invoke_without_command=True, no_args_is_help=False,
)


@worlds_app.callback()
def worlds(ctx: typer.Context) -> None:
    """List the built-in worlds: name, free area, size, T_max and description."""
    if ctx.invoked_subcommand is not None:
        return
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
    from pulslam.sims.procgen import FAMILIES

    typer.echo(f"generated families: {', '.join(FAMILIES)} (e.g. generated:rooms/17; "
               "pulslam worlds generate --help)")


def _param_value(text: str) -> object:
    values: list[object] = []
    for token in text.split(","):
        token = token.strip()
        try:
            number = float(token)
        except ValueError:
            values.append(token)
            continue
        values.append(int(number) if number.is_integer() and "." not in token else number)
    return values[0] if len(values) == 1 else tuple(values)


def parse_params(items: list[str] | None) -> dict[str, object]:
    """``--param key=value`` options: a number, ``low,high`` or a word (``shape=L,U``)."""
    params: dict[str, object] = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise InvalidArgumentError(f"--param {item!r}: expected key=value, e.g. "
                                       "area=40,80 or door_width=0.9")
        params[key.strip()] = _param_value(value)
    return params


@worlds_app.command("generate")
def generate_worlds(
    family: Annotated[str, typer.Option("--family", help="rooms | corridors | clutter | house")],
    out: Annotated[Path, typer.Option("--out", help="folder to write the worlds into")],
    n: Annotated[int, typer.Option("--n", help="number of worlds (consecutive seeds)")] = 20,
    seed: Annotated[int | None, typer.Option(
        "--seed", help="first seed (default: the first seed of --split)")] = None,
    split: Annotated[str, typer.Option(
        "--split", help="train | validation | test: the seeds must lie in it")] = "train",
    fmt: Annotated[str, typer.Option(
        "--format", help="yaml (world YAML) | ros (map_server PGM + YAML)")] = "yaml",
    param: Annotated[list[str] | None, typer.Option(
        "--param", help="generator parameter key=value (repeatable), e.g. area=40,80")] = None,
    force: Annotated[bool, typer.Option("--force", help="overwrite existing files")] = False,
) -> None:
    """Write N generated worlds of one family as files that load back to the same raster
    (each is checked by loading it back)."""
    import numpy as np

    from pulslam.sims import load_world
    from pulslam.sims.procgen import check_seed, generate
    from pulslam.sims.procgen.export import FORMATS, save_world
    from pulslam.sims.procgen.generator import check_family
    from pulslam.sims.procgen.params import validate
    from pulslam.sims.procgen.splits import check_split

    check_family(family)
    if fmt not in FORMATS:
        raise InvalidArgumentError(f"--format {fmt!r}: expected one of {', '.join(FORMATS)}")
    seeds_of_split = check_split(split)
    first = seeds_of_split.start if seed is None else seed
    if not 1 <= n <= len(seeds_of_split):
        raise InvalidArgumentError(f"--n {n}: expected 1 … {len(seeds_of_split)} (the size "
                                   f"of the {split} split)")
    if first not in seeds_of_split or first + n - 1 not in seeds_of_split:
        raise InvalidArgumentError(
            f"--seed {first} --n {n}: seeds {first}–{first + n - 1} leave the {split} split "
            f"({seeds_of_split.start}–{seeds_of_split.stop - 1}); see --split")
    params = parse_params(param)
    validate(family, params)  # a bad parameter fails before anything is written
    seeds = [check_seed(s, split) for s in range(first, first + n)]
    if out.exists() and not out.is_dir():
        raise InvalidArgumentError(f"--out {out}: exists and is not a folder")
    stems = [out / f"{family}_{s}" for s in seeds]
    suffixes = (".yaml",) if fmt == "yaml" else (".yaml", ".pgm")
    taken = [p for st in stems for suf in suffixes if (p := st.with_name(st.name + suf)).exists()]
    if taken and not force:
        raise InvalidArgumentError(f"--out {out}: {taken[0].name} (and {len(taken) - 1} more) "
                                   "already exist; pass --force to overwrite")
    out.mkdir(parents=True, exist_ok=True)
    for s, stem in zip(seeds, stems, strict=True):
        world = generate(family, s, **params)
        files = save_world(world, stem, fmt)
        back = load_world(str(files[-1]))
        same = np.array_equal(back.occupancy, world.occupancy)
        area_ok = abs(back.free_area - world.free_area) <= 0.01 * world.free_area
        if not (same and area_ok):
            raise InvalidArgumentError(f"{files[-1]}: loads back to a different world "
                                       f"(raster equal: {same}, free area {back.free_area:.2f} "
                                       f"vs {world.free_area:.2f} m²)")
        typer.echo(f"{files[-1]}  {world.name}  free area {world.free_area:.1f} m²  "
                   f"{world.size[0]:.1f} × {world.size[1]:.1f} m  (loads back identical)")


@worlds_app.command("sheet")
def contact_sheet(
    family: Annotated[str, typer.Option("--family", help="rooms | corridors | clutter | house")],
    out: Annotated[Path, typer.Option("--out", help="image to write (.png, .pdf, .svg)")],
    n: Annotated[int, typer.Option("--n", help="number of worlds")] = 16,
    split: Annotated[str, typer.Option("--split", help="train | validation | test")] = "test",
    seed: Annotated[int | None, typer.Option(
        "--seed", help="first seed (default: the first seed of --split)")] = None,
    columns: Annotated[int, typer.Option("--columns", help="panels per row")] = 4,
) -> None:
    """Draw a contact sheet: N generated worlds of one family side by side."""
    from pulslam.plots.procgen import plot_contact_sheet
    from pulslam.sims.procgen import check_seed, generate
    from pulslam.sims.procgen.generator import check_family
    from pulslam.sims.procgen.splits import check_split

    check_family(family)
    seeds_of_split = check_split(split)
    first = seeds_of_split.start if seed is None else seed
    if not 1 <= n <= 64:
        raise InvalidArgumentError(f"--n {n}: expected 1 … 64 worlds on one sheet")
    if not 1 <= columns <= 16:
        raise InvalidArgumentError(f"--columns {columns}: expected 1 … 16")
    seeds = [check_seed(s, split) for s in range(first, first + n)]
    worlds = [generate(family, s) for s in seeds]
    plot_contact_sheet(worlds, out, columns=columns,
                       title=f"generated:{family} — {split} seeds {seeds[0]}–{seeds[-1]}")
    typer.echo(f"wrote {out} ({n} {family} worlds, free area "
               f"{min(w.free_area for w in worlds):.0f}–{max(w.free_area for w in worlds):.0f} m²)")


SHOW_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg")
"""Image types ``show`` writes; the suffix chooses the format, so bytes match the name."""


def show(
    world: Annotated[str, typer.Argument(
        help="built-in world name, generated:<family>/<seed>, or a world/map file")],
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
    """Add the ``worlds`` (with ``worlds generate``) and ``show`` commands to ``app``."""
    app.add_typer(worlds_app, name="worlds")
    app.command("show")(show)

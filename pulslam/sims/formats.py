"""World loaders: world YAML of primitives, ROS map_server maps, plain images.

* **World YAML** (``*.yaml`` without an ``image`` key): outer ``bounds`` (the interior of a
  rectangular room; its walls are drawn outside it), ``walls`` (polylines with thickness),
  ``boxes`` (rotated rectangles), ``circles`` (cylinders), ``polygons``, and metadata
  (``name``, ``description``, ``starts``, ``t_max``, ``area_env``). See ``docs/worlds.md``.
* **ROS map** (``*.yaml`` with ``image``): ``resolution``, ``origin [x, y, yaw]``, ``negate``,
  ``occupied_thresh``, ``free_thresh`` as map_server reads them (a pixel's occupancy
  probability is ``(255 − v)/255``, or ``v/255`` if negated; above ``occupied_thresh`` →
  occupied, below ``free_thresh`` → free, else unknown). Unknown cells block rays and motion
  unless ``unknown_blocks: false``. Optional pulslam keys: ``name``, ``description``,
  ``starts``, ``t_max``, ``area_env``.
* **Plain image** (``.png``, ``.pgm``, …) with a resolution given by the caller, read like a
  ROS map with map_server's default thresholds.

Images whose header declares more than :data:`MAX_IMAGE_PIXELS` pixels are refused before
decoding.
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from pulslam.errors import ConfigError, UnknownNameError, WorldError
from pulslam.sims import shapes
from pulslam.sims.world import DEFAULT_ROBOT_RADIUS, MAX_RASTER_CELLS, World, make_world
from pulslam.types import FloatArray
from pulslam.yamlio import check_value_types, load_yaml_file

MAX_IMAGE_PIXELS = MAX_RASTER_CELLS
"""Largest map image accepted (25 M pixels), checked on the header before decoding."""

IMAGE_SUFFIXES = (".png", ".pgm", ".ppm", ".pbm", ".bmp", ".jpg", ".jpeg", ".gif", ".tif",
                  ".tiff")
"""File suffixes read as plain map images."""

MAX_COORDINATE = 1_000_000.0
"""Largest coordinate or length accepted in a world file, m (a 1000 km world; beyond it the
rasteriser's cell arithmetic overflows)."""

_BUILTIN_PACKAGE = "pulslam.sims"
_BUILTIN_FOLDER = "worlds"


# ----------------------------------------------------------------------------- world YAML
Point = tuple[float, float]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class BoundsSpec(_Strict):
    """The interior of the outer room; walls of ``wall_thickness`` are drawn outside it."""

    xmin: float
    ymin: float
    xmax: float
    ymax: float
    wall_thickness: float = Field(0.1, gt=0)


class WallSpec(_Strict):
    """A polyline wall."""

    points: list[Point] = Field(min_length=2)
    thickness: float = Field(0.1, gt=0)


class BoxSpec(_Strict):
    """A rotated rectangle (tables, cabinets, boxes, wall blocks)."""

    center: Point
    size: Point
    angle: float = 0.0

    @field_validator("size")
    @classmethod
    def _positive(cls, v: Point) -> Point:
        if v[0] <= 0 or v[1] <= 0:
            raise ValueError("both sides must be > 0 m")
        return v


class CircleSpec(_Strict):
    """A cylinder."""

    center: Point
    radius: float = Field(gt=0)


class PolygonSpec(_Strict):
    """A simple polygon."""

    points: list[Point] = Field(min_length=3)


class WorldSpec(_Strict):
    """The top level of a world YAML file."""

    name: str | None = None
    description: str = ""
    resolution: float = Field(0.02, gt=0)
    bounds: BoundsSpec
    walls: list[WallSpec] = []
    boxes: list[BoxSpec] = []
    circles: list[CircleSpec] = []
    polygons: list[PolygonSpec] = []
    starts: list[tuple[float, float, float]] = []
    t_max: float | None = Field(None, gt=0)
    area_env: float | None = Field(None, gt=0)


class RosMapSpec(_Strict):
    """A ROS map_server YAML, plus pulslam's optional metadata keys."""

    image: str
    resolution: float = Field(gt=0)
    origin: tuple[float, float, float]
    negate: int = Field(0, ge=0, le=1)
    occupied_thresh: float = Field(0.65, ge=0, le=1)
    free_thresh: float = Field(0.196, ge=0, le=1)
    mode: str = "trinary"
    unknown_blocks: bool = True
    name: str | None = None
    description: str = ""
    starts: list[tuple[float, float, float]] = []
    t_max: float | None = Field(None, gt=0)
    area_env: float | None = Field(None, gt=0)


def _validate(model: type[BaseModel], data: Any, path: Path) -> Any:
    if not isinstance(data, dict):
        raise WorldError(f"{path}: top level must be a mapping of keys, "
                         f"got {type(data).__name__}")
    try:
        spec = model.model_validate(data)
        check_value_types(data, spec.model_dump(), str(path))  # no true-as-1.0
        _check_magnitudes(spec, path)
        return spec
    except ConfigError as err:
        raise WorldError(str(err)) from None
    except ValidationError as err:
        first = err.errors()[0]
        loc = ".".join(str(p) for p in first["loc"]) or "<root>"
        if first["type"] == "extra_forbidden":
            known = ", ".join(model.model_fields)
            raise WorldError(f"{path}: unknown key {loc!r}; valid keys here: {known}") from None
        value = first.get("input")
        shown = repr(value) if not isinstance(value, dict) else "{…}"
        raise WorldError(f"{path}: field {loc!r} = {shown}: {first['msg']}") from None


def _check_magnitudes(spec: BaseModel, path: Path) -> None:
    """Refuse a coordinate or length beyond :data:`MAX_COORDINATE` (every float of a world
    spec except ``t_max`` and ``area_env``, which are not lengths)."""

    def walk(value: Any, where: str) -> None:
        if isinstance(value, dict):
            for key, item in value.items():
                if key not in ("t_max", "area_env"):
                    walk(item, f"{where}.{key}" if where else str(key))
        elif isinstance(value, list | tuple):
            for index, item in enumerate(value):
                walk(item, f"{where}[{index}]")
        elif (isinstance(value, float | int) and not isinstance(value, bool)
              and abs(value) > MAX_COORDINATE):
            raise WorldError(f"{path}: {where} = {value:g} is beyond ±{MAX_COORDINATE:g} m")

    walk(spec.model_dump(), "")


def rasterize_spec(spec: WorldSpec, where: str = "world") -> tuple[NDArray[np.bool_], FloatArray]:
    """Rasterise a :class:`WorldSpec`: ``(occupancy (H, W) bool, origin (2,))``."""
    b = spec.bounds
    if not (b.xmax > b.xmin and b.ymax > b.ymin):
        raise WorldError(f"{where}: bounds must have xmax > xmin and ymax > ymin, got "
                         f"x [{b.xmin}, {b.xmax}], y [{b.ymin}, {b.ymax}]")
    res = spec.resolution
    pad = b.wall_thickness + res
    origin = np.array([b.xmin - pad, b.ymin - pad], dtype=np.float64)
    w = math.ceil((b.xmax - b.xmin + 2 * pad) / res - 1e-9)
    h = math.ceil((b.ymax - b.ymin + 2 * pad) / res - 1e-9)
    if w * h > MAX_RASTER_CELLS:
        raise WorldError(f"{where}: bounds at resolution {res} m give {h}×{w} cells, more than "
                         f"the limit of {MAX_RASTER_CELLS}; use a coarser resolution")
    if b.wall_thickness < res:
        raise WorldError(f"{where}: bounds.wall_thickness {b.wall_thickness} m is thinner than "
                         f"the resolution {res} m; rays could pass through the outer wall")
    for i, wall in enumerate(spec.walls):
        if wall.thickness < res:
            raise WorldError(f"{where}: walls[{i}].thickness {wall.thickness} m is thinner than "
                             f"the resolution {res} m; rays could pass through it")
    grid = np.zeros((h, w), dtype=bool)
    t = b.wall_thickness
    ring = [(b.xmin - t / 2, b.ymin - t / 2), (b.xmax + t / 2, b.ymin - t / 2),
            (b.xmax + t / 2, b.ymax + t / 2), (b.xmin - t / 2, b.ymax + t / 2)]
    for k in range(4):
        shapes.paint_segment(grid, origin, res, ring[k], ring[(k + 1) % 4], t)
    for wall in spec.walls:
        for a, c in zip(wall.points[:-1], wall.points[1:], strict=True):
            shapes.paint_segment(grid, origin, res, a, c, wall.thickness)
    for box in spec.boxes:
        shapes.paint_box(grid, origin, res, box.center[0], box.center[1],
                         box.size[0], box.size[1], box.angle)
    for circle in spec.circles:
        shapes.paint_circle(grid, origin, res, circle.center[0], circle.center[1],
                            circle.radius)
    for poly in spec.polygons:
        shapes.paint_polygon(grid, origin, res, np.asarray(poly.points))
    return grid, origin



def load_world_yaml(path: Path, data: dict[str, Any],
                    robot_radius: float = DEFAULT_ROBOT_RADIUS) -> World:
    """Build a world from a parsed world YAML file of primitives."""
    spec: WorldSpec = _validate(WorldSpec, data, path)
    try:
        grid, origin = rasterize_spec(spec, str(path))
    except (OverflowError, ValueError, MemoryError) as err:
        if isinstance(err, WorldError):
            raise
        raise WorldError(f"{path}: the shapes cannot be drawn ({type(err).__name__}: {err})"
                         ) from None
    return make_world(
        spec.name or path.stem, grid, spec.resolution, origin, description=spec.description,
        start_poses=[list(s) for s in spec.starts] or None, t_max=spec.t_max,
        area_env=spec.area_env, robot_radius=robot_radius, source=str(path),
    )


# ----------------------------------------------------------------------------- images
def declared_image_size(path: Path) -> tuple[int, int] | None:
    """``(width, height)`` declared by a PNG or PNM (PGM/PPM/PBM) header, read without
    decoding anything; ``None`` for other formats or unreadable headers."""
    with path.open("rb") as handle:
        head = handle.read(512)
    if head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR" and len(head) >= 24:
        return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
    if len(head) >= 2 and head[:1] == b"P" and head[1:2] in b"123456":
        # PNM: magic, then width and height as ASCII, separated by whitespace and comments
        fields: list[int] = []
        for line in head[2:].split(b"\n"):
            for token in line.split(b"#", 1)[0].split():
                if not token.isdigit():
                    return None
                fields.append(int(token))
                if len(fields) == 2:
                    return fields[0], fields[1]
    return None


def _too_big(path: Path, w: int, h: int) -> WorldError:
    from PIL import Image

    if w * h > 2 * Image.MAX_IMAGE_PIXELS:  # sizes PIL itself would refuse as a bomb
        return WorldError(f"{path}: image of {w}×{h} pixels exceeds the pixel limit of "
                          f"{MAX_IMAGE_PIXELS}")
    return WorldError(f"{path}: image of {w}×{h} pixels exceeds the limit of "
                      f"{MAX_IMAGE_PIXELS} pixels")


def read_gray_image(path: Path) -> NDArray[np.float64]:
    """``(H, W) float64`` grey values 0–255 of an image file, top row first.

    Colour images are averaged over their colour channels (as map_server does); alpha is
    ignored. Refuses missing files, non-images and images larger than
    :data:`MAX_IMAGE_PIXELS` (checked on the header, before decoding).
    """
    from PIL import Image, UnidentifiedImageError

    if not path.is_file():
        raise WorldError(f"{path}: image file not found")
    declared = declared_image_size(path)
    if declared is not None and declared[0] * declared[1] > MAX_IMAGE_PIXELS:
        raise _too_big(path, *declared)
    try:
        with Image.open(path) as im:
            w, h = im.size
            if w * h > MAX_IMAGE_PIXELS:
                raise _too_big(path, w, h)
            if w < 2 or h < 2:
                raise WorldError(f"{path}: image of {w}×{h} pixels is too small for a map")
            if im.mode in ("RGB", "RGBA", "P", "PA", "CMYK", "YCbCr", "LAB", "HSV"):
                rgb = np.asarray(im.convert("RGB"), dtype=np.float64)
                return rgb.mean(axis=2)
            if im.mode in ("I;16", "I;16B", "I;16L", "I", "F"):
                arr = np.asarray(im, dtype=np.float64)
                top = float(arr.max()) if arr.size else 0.0
                return arr * (255.0 / 65535.0) if top > 255 else arr
            return np.asarray(im.convert("L"), dtype=np.float64)
    except UnidentifiedImageError:
        raise WorldError(f"{path}: not an image file (expected PGM/PNG/…)") from None
    except Image.DecompressionBombError:
        raise WorldError(f"{path}: image exceeds the pixel limit of {MAX_IMAGE_PIXELS}") from None
    except (OSError, ValueError, SyntaxError) as err:
        raise WorldError(f"{path}: cannot decode image: {err}") from None


def classify_map(gray: NDArray[np.float64], negate: bool, occupied_thresh: float,
                 free_thresh: float) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """map_server's trinary reading of grey values (top row first).

    Returns ``(occupied, free)`` boolean rasters with **row 0 at the lowest y** (flipped).
    """
    p = gray / 255.0 if negate else (255.0 - gray) / 255.0
    occupied = p > occupied_thresh
    free = p < free_thresh
    return np.flipud(occupied), np.flipud(free)


def image_world(
    path: Path,
    resolution: float,
    origin: tuple[float, float] = (0.0, 0.0),
    *,
    negate: bool = False,
    occupied_thresh: float = 0.65,
    free_thresh: float = 0.196,
    unknown_blocks: bool = True,
    name: str | None = None,
    description: str = "",
    start_poses: list[list[float]] | None = None,
    t_max: float | None = None,
    area_env: float | None = None,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
    source: str | None = None,
) -> World:
    """A world from a map image (a ROS map's PGM/PNG or any grey image).

    Args:
        resolution: metres per pixel.
        origin: world ``(x, y)`` of the lower-left corner of the image's bottom-left pixel.
        unknown_blocks: whether cells neither free nor occupied block rays and motion.
            Either way unknown cells never count as free area.
    """
    if not (math.isfinite(resolution) and resolution > 0):
        raise WorldError(f"{path}: resolution {resolution!r} must be a positive number of "
                         "metres per pixel")
    if not free_thresh <= occupied_thresh:
        raise WorldError(f"{path}: free_thresh {free_thresh} must not exceed occupied_thresh "
                         f"{occupied_thresh}")
    gray = read_gray_image(path)
    occupied, free = classify_map(gray, negate, occupied_thresh, free_thresh)
    blocked = ~free if unknown_blocks else occupied
    return make_world(
        name or path.stem, blocked, resolution, origin, description=description,
        start_poses=start_poses or None, t_max=t_max, area_env=area_env,
        robot_radius=robot_radius, source=source or str(path), free_cells=free,
    )


def load_ros_map(path: Path, data: dict[str, Any],
                 robot_radius: float = DEFAULT_ROBOT_RADIUS) -> World:
    """Build a world from a parsed ROS map_server YAML file."""
    spec: RosMapSpec = _validate(RosMapSpec, data, path)
    if spec.mode not in ("trinary", "scale"):
        raise WorldError(f"{path}: field 'mode' = {spec.mode!r}: only 'trinary' and 'scale' "
                         "maps are supported")
    if abs(spec.origin[2]) > 1e-9:
        raise WorldError(f"{path}: field 'origin' yaw = {spec.origin[2]!r}: rotated maps are "
                         "not supported; the yaw must be 0")
    image = Path(spec.image)
    if not image.is_absolute():
        image = path.parent / image
    return image_world(
        image, spec.resolution, (spec.origin[0], spec.origin[1]), negate=bool(spec.negate),
        occupied_thresh=spec.occupied_thresh, free_thresh=spec.free_thresh,
        unknown_blocks=spec.unknown_blocks, name=spec.name or path.stem,
        description=spec.description, start_poses=[list(s) for s in spec.starts] or None,
        t_max=spec.t_max, area_env=spec.area_env, robot_radius=robot_radius, source=str(path),
    )


def save_ros_map(world: World, stem: str | Path) -> tuple[Path, Path]:
    """Write ``world`` as a ROS map_server map ``stem.pgm`` + ``stem.yaml`` (atomically).

    Blocked cells become black (0), all others white (254); the image's top row is the
    raster's highest-y row, ``origin`` the lower-left corner, thresholds map_server's
    defaults. The YAML also carries the world's ``name``, ``description``, ``starts`` and
    ``t_max`` so :func:`load_world` restores them.

    Returns:
        ``(pgm_path, yaml_path)``.
    """
    import yaml

    from pulslam.atomic import write_bytes, write_text

    stem = Path(stem)
    pgm = stem.with_name(stem.name + ".pgm")
    meta_path = stem.with_name(stem.name + ".yaml")
    pixels = np.where(world.occupancy, 0, 254).astype(np.uint8)
    pixels = np.ascontiguousarray(np.flipud(pixels))
    rows, cols = pixels.shape
    header = f"P5\n# pulslam world {world.name}\n{cols} {rows}\n255\n".encode("ascii")
    write_bytes(pgm, header + pixels.tobytes())
    meta: dict[str, Any] = {
        "image": pgm.name,
        "resolution": float(world.resolution),
        "origin": [float(world.origin[0]), float(world.origin[1]), 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
        "name": world.name,
        "description": world.description,
        "starts": [[float(v) for v in pose] for pose in world.start_poses],
        "t_max": float(world.t_max),
    }
    write_text(meta_path, yaml.safe_dump(meta, sort_keys=False, allow_unicode=True))
    return pgm, meta_path


# ----------------------------------------------------------------------------- entry points
def _builtin_dir() -> Path:
    return Path(str(resources.files(_BUILTIN_PACKAGE).joinpath(_BUILTIN_FOLDER)))


def list_worlds() -> list[str]:
    """Names of the built-in worlds (files under ``pulslam/sims/worlds/``), sorted."""
    return sorted(p.stem for p in _builtin_dir().glob("*.yaml"))


def builtin_world_path(name: str) -> Path:
    """The file of built-in world ``name``; :class:`UnknownNameError` if there is none."""
    path = _builtin_dir() / f"{name}.yaml"
    if not path.is_file():
        raise UnknownNameError(f"unknown world {name!r}; built-in worlds: "
                               f"{', '.join(list_worlds())} (or give a file path)")
    return path


def _plugin_world(text: str, robot_radius: float, error: type[Exception]) -> World:
    """The world of a ``pulslam.worlds`` plugin, else ``error`` listing what would be valid."""
    from pulslam.plugins import load_plugin_world, plugin_names

    world = load_plugin_world(text, robot_radius)
    if world is not None:
        return world
    plugins = ", ".join(plugin_names("worlds")) or "none installed"
    if error is UnknownNameError:
        raise UnknownNameError(f"unknown world {text!r}; built-in worlds: "
                               f"{', '.join(list_worlds())}; plugin worlds: {plugins} "
                               "(or give a file path)")
    raise error(f"{text}: world file not found (give a built-in name: "
                f"{', '.join(list_worlds())}; a plugin world: {plugins}; "
                "or a .yaml/.pgm/.png file)")


def load_world(
    name_or_path: str | Path,
    *,
    resolution: float | None = None,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
) -> World:
    """Load a built-in world by name (``env1`` … ``env4``, ``lab``, ``tb3_house``), a
    generated world (``generated:rooms/17``, see :mod:`pulslam.sims.procgen`) or a file.

    Args:
        name_or_path: a built-in name, a generated world's name, a world YAML, a ROS map
            YAML, or a map image.
        resolution: metres per pixel; required for a plain image, ignored otherwise.
        robot_radius: footprint radius (m) for the free region and start-pose checks.

    Raises:
        UnknownNameError: a bare name that is neither built in nor an existing file.
        WorldError: a missing, malformed or invalid file (the message names file and field).
    """
    text = str(name_or_path)
    if isinstance(name_or_path, str) and text.startswith("generated:"):
        from pulslam.sims.procgen.sources import load_generated  # generated:<family>/<seed>

        return load_generated(text, robot_radius=robot_radius)
    is_name = isinstance(name_or_path, str) and "/" not in text and "." not in text
    path = Path(text)
    if is_name and not path.is_file():  # a folder called "env1" must not shadow the world
        if not (_builtin_dir() / f"{text}.yaml").is_file():
            return _plugin_world(text, robot_radius, UnknownNameError)
        path = builtin_world_path(text)
    if not path.exists():
        return _plugin_world(text, robot_radius, WorldError)
    if path.is_dir():
        raise WorldError(f"{path}: is a folder, expected a world file (.yaml/.pgm/.png)")
    suffix = path.suffix.lower()
    if suffix in (".yaml", ".yml"):
        data = load_yaml_file(path, error=WorldError)
        if isinstance(data, dict) and "image" in data:
            return load_ros_map(path, data, robot_radius)
        return load_world_yaml(path, data if data is not None else {}, robot_radius)
    if suffix in IMAGE_SUFFIXES:
        if resolution is None:
            raise WorldError(f"{path}: a plain map image needs a resolution in m per pixel "
                             "(e.g. --resolution 0.05), or a ROS map .yaml beside it")
        return image_world(path, resolution, robot_radius=robot_radius)
    raise WorldError(f"{path}: unknown world file type {suffix!r}; expected .yaml, .yml or "
                     f"an image ({', '.join(IMAGE_SUFFIXES)})")

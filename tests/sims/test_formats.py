"""Loaders: ROS map round trip, world YAML, plain images, and refusals of bad input."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from pulslam.errors import UnknownNameError, WorldError
from pulslam.sims import list_worlds, load_world


def write_map(tmp: Path, gray: np.ndarray, **keys: object) -> Path:
    """Write ``gray`` (top row first) as a PGM and a map_server YAML beside it."""
    Image.fromarray(gray.astype(np.uint8), mode="L").save(tmp / "m.pgm")
    meta = {"image": "m.pgm", "resolution": 0.1, "origin": [-1.0, -2.0, 0.0], "negate": 0,
            "occupied_thresh": 0.65, "free_thresh": 0.196, **keys}
    lines = [f"{k}: {v}" for k, v in meta.items()]
    (tmp / "m.yaml").write_text("\n".join(lines) + "\n")
    return tmp / "m.yaml"


def room_image(h: int = 30, w: int = 40) -> np.ndarray:
    """A room: border walls (0 = black = occupied), free inside (254), one unknown patch."""
    g = np.full((h, w), 254, dtype=np.uint8)
    g[0, :] = g[-1, :] = g[:, 0] = g[:, -1] = 0
    g[2:5, 30:35] = 205  # map_server's unknown grey
    return g


def test_ros_map_round_trip(tmp_path: Path) -> None:
    gray = room_image()
    gray[1, 1] = 0  # a marker in the image's top-left corner = highest y, lowest x
    world = load_world(write_map(tmp_path, gray, name="unit"))
    assert world.name == "unit"
    assert world.resolution == 0.1
    assert world.origin.tolist() == [-1.0, -2.0]
    assert world.shape == (30, 40)
    # the image's top row is the highest y: flipped so row 0 is the lowest y
    assert np.array_equal(world.occupancy, np.flipud(gray != 254))
    row, col = world.world_to_cell(np.array([-1.0 + 1.5 * 0.1, -2.0 + 28.5 * 0.1]))
    assert (row, col) == (28, 1)
    assert world.occupancy[28, 1]
    # unknown cells block by default and are not free area
    assert world.occupancy[np.flipud(gray == 205)].all()
    assert world.free_area < (28 * 38 - 15) * 0.01


@pytest.mark.parametrize("name", ["env2", "tb3_house"])
def test_save_ros_map_round_trip(tmp_path: Path, builtin_worlds, name: str) -> None:
    from pulslam.sims.formats import save_ros_map

    world = builtin_worlds[name]
    pgm, meta = save_ros_map(world, tmp_path / name)
    with Image.open(pgm) as im:
        assert im.size == (world.shape[1], world.shape[0])
    back = load_world(meta)
    assert back.name == world.name and back.description == world.description
    assert back.resolution == world.resolution
    assert back.origin.tolist() == world.origin.tolist()
    assert np.array_equal(back.occupancy, world.occupancy)
    assert np.array_equal(back.start_poses, world.start_poses)
    assert back.free_area == world.free_area
    assert back.t_max == world.t_max


def test_ros_map_thresholds_and_negate(tmp_path: Path) -> None:
    # probability p = (255 − v)/255: v = 100 → p ≈ 0.61 (unknown at 0.65, occupied at 0.6)
    gray = room_image()
    gray[10:12, 10:12] = 100
    w1 = load_world(write_map(tmp_path, gray, unknown_blocks="false"))
    assert not w1.occupancy[np.flipud(gray == 100)].any()
    assert not w1.free_mask[np.flipud(gray == 100)].any()  # passable, yet not free area
    w2 = load_world(write_map(tmp_path, gray, occupied_thresh=0.6, unknown_blocks="false"))
    assert w2.occupancy[np.flipud(gray == 100)].all()
    # negate: p = v/255, so white walls on black floor
    w3 = load_world(write_map(tmp_path, 255 - room_image(), negate=1))
    assert np.array_equal(w3.occupancy, np.flipud(room_image() != 254))


def test_ros_map_metadata_and_default_start(tmp_path: Path) -> None:
    gray = room_image()
    w = load_world(write_map(tmp_path, gray))
    assert w.start_poses.shape == (1, 3)
    assert w.is_free_pose(*w.start_poses[0, :2])
    w2 = load_world(write_map(tmp_path, gray, starts="[[0.5, 0.0, 3.5]]", t_max=77.0))
    assert w2.start_poses[0].tolist() == pytest.approx([0.5, 0.0, 3.5 - 2 * np.pi])
    assert w2.t_max == 77.0


def test_plain_image_needs_a_resolution(tmp_path: Path) -> None:
    path = tmp_path / "plan.png"
    Image.fromarray(room_image(), mode="L").save(path)
    with pytest.raises(WorldError, match="resolution"):
        load_world(path)
    w = load_world(path, resolution=0.05)
    assert w.resolution == 0.05
    assert w.origin.tolist() == [0.0, 0.0]
    assert np.array_equal(w.occupancy, np.flipud(room_image() != 254))


def test_world_yaml_primitives(tmp_path: Path) -> None:
    (tmp_path / "w.yaml").write_text(
        "name: tiny\nresolution: 0.05\n"
        "bounds: {xmin: 0, ymin: 0, xmax: 4, ymax: 2, wall_thickness: 0.1}\n"
        "boxes: [{center: [3.0, 1.0], size: [0.5, 0.5]}]\n"
        "circles: [{center: [2.0, 1.0], radius: 0.25}]\n"
        "starts: [[0.5, 1.0, 0.0]]\nt_max: 12.5\n")
    w = load_world(tmp_path / "w.yaml")
    assert (w.name, w.t_max) == ("tiny", 12.5)
    r = w.robot_radius
    want = 4 * 2 - (4 - np.pi) * r * r - 0.25 - np.pi * 0.25**2
    assert w.free_area == pytest.approx(want, abs=0.1)


BAD_YAML = {
    "unknown key": ("bounds: {xmin: 0, ymin: 0, xmax: 1, ymax: 1}\ncolour: red\n",
                    "unknown key 'colour'"),
    "negative resolution": ("resolution: -0.1\nbounds: {xmin: 0, ymin: 0, xmax: 1, ymax: 1}\n",
                            "resolution"),
    "malformed": ("bounds: {xmin: 0, ymin: [\n", "malformed YAML"),
    "start in obstacle": ("bounds: {xmin: 0, ymin: 0, xmax: 2, ymax: 2}\n"
                          "circles: [{center: [1, 1], radius: 0.3}]\nstarts: [[1, 1, 0]]\n",
                          "inside an obstacle"),
    "empty bounds": ("bounds: {xmin: 1, ymin: 0, xmax: 1, ymax: 1}\n", "xmax > xmin"),
    "not a mapping": ("- 1\n- 2\n", "mapping"),
    "huge raster": ("resolution: 0.001\nbounds: {xmin: 0, ymin: 0, xmax: 100, ymax: 100}\n",
                    "limit"),
    "nan": ("bounds: {xmin: 0, ymin: 0, xmax: .nan, ymax: 1}\n", "xmax"),
}


@pytest.mark.parametrize("case", sorted(BAD_YAML))
def test_bad_world_yaml_is_refused_with_file_and_field(tmp_path: Path, case: str) -> None:
    text, needle = BAD_YAML[case]
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(WorldError, match=needle) as info:
        load_world(path)
    assert str(path) in str(info.value)


def test_bad_ros_maps_are_refused(tmp_path: Path) -> None:
    with pytest.raises(WorldError, match="resolution"):
        load_world(write_map(tmp_path, room_image(), resolution=-0.05))
    with pytest.raises(WorldError, match="unknown key 'colour'"):
        load_world(write_map(tmp_path, room_image(), colour="red"))
    with pytest.raises(WorldError, match="yaw"):
        load_world(write_map(tmp_path, room_image(), origin=[0.0, 0.0, 0.5]))
    # an "image" that is not one
    (tmp_path / "m.pgm").write_text("hello")
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n")
    with pytest.raises(WorldError, match="not an image"):
        load_world(tmp_path / "m.yaml")
    (tmp_path / "m.yaml").write_text("image: gone.pgm\nresolution: 0.1\norigin: [0, 0, 0]\n")
    with pytest.raises(WorldError, match=r"gone\.pgm: image file not found"):
        load_world(tmp_path / "m.yaml")


def png_header_only(path: Path, width: int, height: int) -> None:
    """A PNG whose header declares ``width × height`` pixels but holds no pixel data."""
    def chunk(kind: bytes, body: bytes) -> bytes:
        return (struct.pack(">I", len(body)) + kind + body
                + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr)
                     + chunk(b"IDAT", zlib.compress(b"")) + chunk(b"IEND", b""))


def test_huge_image_is_refused_before_decoding(tmp_path: Path) -> None:
    for side in (6_000, 100_000):  # 36 M and 10 G pixels declared, < 100 bytes on disk
        path = tmp_path / f"huge{side}.png"
        png_header_only(path, side, side)
        with pytest.raises(WorldError, match=rf"{side}×{side} pixels exceeds the .*limit"):
            load_world(path, resolution=0.05)
        pgm = tmp_path / f"huge{side}.pgm"
        pgm.write_bytes(f"P5\n# a comment\n{side} {side}\n255\n".encode() + bytes(8))
        with pytest.raises(WorldError, match=rf"{side}×{side} pixels exceeds the .*limit"):
            load_world(pgm, resolution=0.05)


def test_a_folder_named_like_a_world_does_not_shadow_it(tmp_path: Path, monkeypatch) -> None:
    (tmp_path / "env2").mkdir()
    monkeypatch.chdir(tmp_path)
    assert load_world("env2").name == "env2"
    with pytest.raises(WorldError, match="is a folder"):
        load_world("./env2")


def test_missing_files_and_unknown_names(tmp_path: Path) -> None:
    with pytest.raises(UnknownNameError, match="env1"):
        load_world("no_such_world")
    with pytest.raises(WorldError, match="not found"):
        load_world(tmp_path / "absent.yaml")
    with pytest.raises(WorldError, match="unknown world file type"):
        (tmp_path / "w.txt").write_text("x")
        load_world(tmp_path / "w.txt")
    assert list_worlds() == ["env1", "env2", "env3", "env4", "lab", "tb3_house"]

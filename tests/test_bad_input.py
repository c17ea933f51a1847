"""The bad-input table: every entry point refuses bad input early, cleanly and by name.

Two tables:

* ``API_CASES`` — a library call with a bad file / value → the project exception type
  (:mod:`pulslam.errors`) and a message naming the file, field or value.
* ``CLI_CASES`` — a ``pulslam`` command line → exit status 2, exactly one line on stderr
  (``pulslam: error: …``) naming the file / field / value, never a traceback. Run in process
  (``pulslam.cli.main``); ``test_cli_subprocess_no_traceback`` runs a few through the real
  console script to prove the same holds outside pytest.

Hostile files are crafted byte by byte, never allocated: an image header declaring
50,000 × 50,000 pixels (PNG and PGM), a YAML "billion laughs", a map YAML whose image is
missing or not an image, a truncated gzip CARMEN log, a file over the YAML size limit
(sparse), undecodable bytes where text is expected.

Other owners' tests already cover more bad input of their modules (``tests/sims/test_formats.py``,
``tests/slam/test_carmen.py``, ``tests/interop/*``, ``tests/test_train.py::
test_cli_errors_are_one_line_with_exit_2``, ``tests/test_evaluate.py::test_bad_arguments``,
``tests/explore/test_cli_explore.py``); this table is the cross-cutting view, one or more
cases per entry point.
"""

from __future__ import annotations

import gzip
import os
import struct
import subprocess
import sys
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pulslam.cli import main
from pulslam.errors import (
    CheckpointError,
    ConfigError,
    DataFormatError,
    InvalidArgumentError,
    PulslamError,
    ResultsError,
    UnknownNameError,
    WorldError,
)

# ------------------------------------------------------------------------- hostile files


def png_header(width: int, height: int) -> bytes:
    """A PNG whose IHDR declares ``width × height`` 8-bit grey pixels, with no pixel data."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", b"") + chunk(b"IEND", b"")


def pgm_header(width: int, height: int) -> bytes:
    """A binary PGM (P5) declaring ``width × height`` pixels, followed by only 16 bytes."""
    return f"P5\n{width} {height}\n255\n".encode() + bytes(16)


BILLION_LAUGHS = "\n".join(
    ["lol:", '  l0: &l0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    + [f"  l{i}: &l{i} [" + ", ".join([f"*l{i - 1}"] * 9) + "]" for i in range(1, 10)]
    + ["lsd:", "  alpha: *l9"]
) + "\n"
"""The classic: 10 levels of 9 references each, 81 aliases (under the alias limit) that expand
to 9¹⁰ ≈ 3.5 G strings — printing the bad ``lsd.alpha`` value in an error would never end."""

MANY_ALIASES = "a: &a 1\nb: [" + ", ".join(["*a"] * 300) + "]\n"
"""300 alias references: over the per-document alias limit."""

CARMEN_LOG = "".join(
    f"FLASER 4 1.0 1.1 1.2 1.3 {0.1 * k:.1f} 0 0 {0.1 * k:.1f} 0 0 {k}.0 host {k}.0\n"
    f"ODOM {0.1 * k:.1f} 0 0 0.1 0 0 {k}.0 host {k}.0\n"
    for k in range(200)
)


def write(path: Path, data: str | bytes) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(data, bytes):
        path.write_bytes(data)
    else:
        path.write_text(data)
    return path


def ros_map(tmp: Path, image: str, extra: str = "") -> Path:
    return write(tmp / "map.yaml",
                 f"image: {image}\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\n{extra}")


def truncated_gzip_log(tmp: Path) -> Path:
    data = gzip.compress(CARMEN_LOG.encode())
    return write(tmp / "log.gz", data[: len(data) // 2])


def small_map_image(tmp: Path) -> Path:
    from PIL import Image

    img = np.full((40, 40), 254, dtype=np.uint8)
    img[0, :] = img[-1, :] = img[:, 0] = img[:, -1] = 0
    path = tmp / "room.png"
    Image.fromarray(img).save(path)
    return path


# ----------------------------------------------------------------------------- API cases
def _load_world(arg: Callable[[Path], Any], **kw: Any) -> Callable[[Path], Any]:
    def call(tmp: Path) -> Any:
        from pulslam.sims import load_world

        return load_world(arg(tmp), **kw)

    return call


def _load_config(path: Callable[[Path], Any] | None = None,
                 overrides: tuple[str, ...] = ()) -> Callable[[Path], Any]:
    def call(tmp: Path) -> Any:
        from pulslam.config import load_config

        return load_config(None if path is None else path(tmp), overrides)

    return call


def _env(**kw: Any) -> Callable[[Path], Any]:
    def call(tmp: Path) -> Any:
        from pulslam.env import ExplorationEnv

        return ExplorationEnv(**{"backend": "oracle", **kw})

    return call


def _env_step(action: Any) -> Callable[[Path], Any]:
    def call(tmp: Path) -> Any:
        from pulslam.env import ExplorationEnv

        env = ExplorationEnv(backend="oracle", seed=0)
        env.reset()
        return env.step(action)

    return call


def _carmen(make: Callable[[Path], Path]) -> Callable[[Path], Any]:
    def call(tmp: Path) -> Any:
        from pulslam.slam.carmen import read_carmen

        return read_carmen(make(tmp))

    return call


def _g2o(text: str | bytes) -> Callable[[Path], Any]:
    def call(tmp: Path) -> Any:
        from pulslam.interop.g2o import read_g2o

        return read_g2o(write(tmp / "graph.g2o", text))

    return call


def _reader(module: str, name: str, make: Callable[[Path], Path]) -> Callable[[Path], Any]:
    def call(tmp: Path) -> Any:
        import importlib

        return getattr(importlib.import_module(module), name)(make(tmp))

    return call


API_CASES: list[tuple[str, Callable[[Path], Any], type[Exception], str]] = [
    # --- world loaders
    ("world-unknown-name", _load_world(lambda t: "env9"), UnknownNameError, "env9"),
    ("world-missing-file", _load_world(lambda t: t / "nope.yaml"), WorldError, "nope.yaml"),
    ("world-folder", _load_world(lambda t: t), WorldError, "is a folder"),
    ("world-unknown-suffix", _load_world(lambda t: write(t / "w.txt", "x")), WorldError,
     "'.txt'"),
    ("world-image-without-resolution", _load_world(small_map_image), WorldError,
     "resolution"),
    ("world-image-negative-resolution", _load_world(small_map_image, resolution=-0.05),
     WorldError, "-0.05"),
    ("world-png-50000x50000", _load_world(lambda t: write(t / "big.png", png_header(50_000,
     50_000)), resolution=0.05), WorldError, "limit of 25000000"),
    ("world-pgm-50000x50000", _load_world(lambda t: write(t / "big.pgm", pgm_header(50_000,
     50_000)), resolution=0.05), WorldError, "limit of 25000000"),
    ("world-png-6000x6000", _load_world(lambda t: write(t / "big.png", png_header(6000, 6000)),
     resolution=0.05), WorldError, "6000×6000"),
    ("world-image-1x1", _load_world(lambda t: write(t / "dot.pgm", b"P5\n1 1\n255\n\x00"),
     resolution=0.05), WorldError, "too small"),
    ("world-image-garbage", _load_world(lambda t: write(t / "bad.png", b"not a png at all"),
     resolution=0.05), WorldError, "not an image"),
    ("world-png-truncated-data", _load_world(lambda t: write(t / "cut.png", png_header(64, 64)),
     resolution=0.05), WorldError, "cut.png"),
    ("rosmap-image-missing", _load_world(lambda t: ros_map(t, "missing.pgm")), WorldError,
     "missing.pgm"),
    ("rosmap-image-not-an-image", _load_world(
        lambda t: (write(t / "text.pgm", "hello, I am text\n"), ros_map(t, "text.pgm"))[1]),
     WorldError, "text.pgm"),
    ("rosmap-image-50000x50000", _load_world(
        lambda t: (write(t / "huge.png", png_header(50_000, 50_000)), ros_map(t, "huge.png"))[1]),
     WorldError, "limit of 25000000"),
    ("rosmap-rotated-origin", _load_world(
        lambda t: write(t / "rot.yaml", "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 1.0]\n")),
     WorldError, "yaw"),
    ("rosmap-missing-resolution", _load_world(
        lambda t: write(t / "nores.yaml", "image: m.pgm\norigin: [0, 0, 0]\n")),
     WorldError, "resolution"),
    ("world-yaml-unknown-key", _load_world(lambda t: write(
        t / "w.yaml", "bounds: {xmin: 0, ymin: 0, xmax: 4, ymax: 4}\nwals: []\n")),
     WorldError, "'wals'"),
    ("world-yaml-inverted-bounds", _load_world(lambda t: write(
        t / "w.yaml", "bounds: {xmin: 4, ymin: 0, xmax: 0, ymax: 4}\n")), WorldError, "xmax"),
    ("world-yaml-huge-raster", _load_world(lambda t: write(
        t / "w.yaml", "resolution: 0.001\nbounds: {xmin: 0, ymin: 0, xmax: 1000, ymax: 1000}\n")),
     WorldError, "limit"),
    ("world-yaml-nan", _load_world(lambda t: write(
        t / "w.yaml", "bounds: {xmin: .nan, ymin: 0, xmax: 4, ymax: 4}\n")), WorldError,
     "bounds.xmin"),
    ("world-yaml-billion-laughs", _load_world(lambda t: write(t / "lol.yaml", BILLION_LAUGHS)),
     WorldError, "aliases expand to more than"),
    ("world-yaml-many-aliases", _load_world(lambda t: write(t / "many.yaml", MANY_ALIASES)),
     WorldError, "more than 256 aliases"),
    ("world-yaml-recursive-alias", _load_world(lambda t: write(t / "rec.yaml", "a: &a [*a]\n")),
     WorldError, "recursive alias"),
    ("world-yaml-too-deep", _load_world(lambda t: write(t / "deep.yaml",
                                                        "a: " + "[" * 600 + "]" * 600)),
     WorldError, "nested too deeply"),
    ("world-yaml-list-top-level", _load_world(lambda t: write(t / "l.yaml", "- 1\n- 2\n")),
     WorldError, "mapping"),
    ("world-yaml-binary", _load_world(lambda t: write(t / "b.yaml", b"\xff\xfe\x00garbage")),
     WorldError, "UTF-8"),
    ("world-start-in-wall", lambda t: _env(start=(-100.0, 0.0, 0.0))(t).reset(),
     InvalidArgumentError, "(-100, 0, 0)"),
    # --- configs
    ("config-missing-file", _load_config(lambda t: t / "none.yaml"), ConfigError, "none.yaml"),
    ("config-unknown-section", _load_config(lambda t: write(t / "c.yaml", "nope: {a: 1}\n")),
     ConfigError, "nope"),
    ("config-bad-value", _load_config(lambda t: write(t / "c.yaml", "lsd: {alpha: 1.5}\n")),
     ConfigError, "lsd.alpha"),
    ("config-wrong-type", _load_config(lambda t: write(t / "c.yaml", "train: {n_steps: many}\n")),
     ConfigError, "train.n_steps"),
    ("config-not-a-mapping", _load_config(lambda t: write(t / "c.yaml", "just a string\n")),
     ConfigError, "mapping"),
    ("config-malformed-yaml", _load_config(lambda t: write(t / "c.yaml", "lsd: {alpha: [\n")),
     ConfigError, "c.yaml"),
    ("config-billion-laughs", _load_config(lambda t: write(t / "c.yaml", BILLION_LAUGHS)),
     ConfigError, "aliases expand to more than 1000000 nodes"),
    ("override-billion-laughs", _load_config(overrides=(
        "lsd.alpha=[&a [x, x, x, x], &b [*a, *a, *a, *a], &c [*b, *b, *b, *b], "
        "&d [*c, *c, *c, *c], &e [*d, *d, *d, *d], &f [*e, *e, *e, *e], &g [*f, *f, *f, *f], "
        "&h [*g, *g, *g, *g], &i [*h, *h, *h, *h], &j [*i, *i, *i, *i], *j]",)),
     ConfigError, "override 'lsd.alpha'"),
    ("config-python-tag", _load_config(lambda t: write(
        t / "c.yaml", "lsd: !!python/object/apply:os.system ['echo pwned']\n")), ConfigError,
     "python/object"),
    ("config-over-size-limit", _load_config(
        lambda t: (os.truncate(write(t / "big.yaml", ""), 5 * 1024 * 1024), t / "big.yaml")[1]),
     ConfigError, "exceeds the limit"),
    ("override-no-equals", _load_config(overrides=("lsd.alpha",)), ConfigError, "key=value"),
    ("override-unknown-key", _load_config(overrides=("lsd.alfa=0.9",)), ConfigError,
     "lsd.alfa"),
    ("override-out-of-range", _load_config(overrides=("sim.dt=-1",)), ConfigError, "sim.dt"),
    ("override-into-a-value", _load_config(overrides=("lsd.alpha.x=1",)), ConfigError,
     "lsd.alpha"),
    ("override-empty-key", _load_config(overrides=("=3",)), ConfigError, "empty key"),
    ("override-section-as-value", _load_config(overrides=("sim=3",)), ConfigError, "'sim'"),
    ("override-grid-clamps", _load_config(overrides=("slam.grid.l_min=-0.1",)), ConfigError,
     "l_min"),
    # --- env arguments
    ("env-dt-zero", _env(dt=0), InvalidArgumentError, "dt"),
    ("env-dt-nan", _env(dt=float("nan")), InvalidArgumentError, "dt"),
    ("env-n-beams-0", _env(n_beams=0), InvalidArgumentError, "0"),
    ("env-n-beams-too-many", _env(n_beams=361), InvalidArgumentError, "361"),
    ("env-reward-kind", _env(reward="best"), PulslamError, "best"),
    ("env-beam-sampling", _env(beam_sampling="max"), PulslamError, "max"),
    ("env-success-coverage", _env(success_coverage=1.5), InvalidArgumentError, "1.5"),
    ("env-render-mode", _env(render_mode="human"), InvalidArgumentError, "human"),
    ("env-backend", _env(backend="cartographer"), UnknownNameError, "cartographer"),
    ("env-world", _env(world="atlantis"), UnknownNameError, "atlantis"),
    ("env-override", _env(overrides=("lsd.omega=0",)), ConfigError, "lsd.omega"),
    ("env-world-not-a-world", _env(world=123), InvalidArgumentError, "123"),
    ("env-config-not-a-config", _env(config={"lsd": {}}), InvalidArgumentError, "dict"),
    ("env-overrides-a-string", _env(overrides="lsd.alpha=0.9"), ConfigError, "list"),
    ("env-backend-object", _env(backend=object()), InvalidArgumentError, "lacks reset"),
    ("env-seed-negative", lambda t: _env(seed=-1)(t).reset(), InvalidArgumentError, "-1"),
    ("env-reset-seed-str", lambda t: _env()(t).reset(seed="7"), InvalidArgumentError, "'7'"),
    ("env-reset-start-str", lambda t: _env()(t).reset(options={"start": "home"}),
     InvalidArgumentError, "'home'"),
    ("env-step-action-3", _env_step(3), InvalidArgumentError, "3"),
    ("env-step-action-str", _env_step("left"), InvalidArgumentError, "left"),
    ("env-step-action-float", _env_step(0.5), InvalidArgumentError, "0.5"),
    # --- CARMEN / g2o / bag / TUM readers
    ("carmen-truncated-gzip", _carmen(truncated_gzip_log), DataFormatError, "truncated"),
    ("carmen-missing-file", _carmen(lambda t: t / "none.log"), DataFormatError, "none.log"),
    ("carmen-short-odom", _carmen(lambda t: write(t / "a.log", "ODOM 1 2 3\n")),
     DataFormatError, ":1:"),
    ("carmen-bad-number", _carmen(lambda t: write(
        t / "b.log", "# header\nFLASER 2 1.0 x 0 0 0 0 0 0 1.0 h 1.0\n")), DataFormatError,
     ":2:"),
    ("carmen-negative-range", _carmen(lambda t: write(
        t / "c.log", "FLASER 2 1.0 -1.0 0 0 0 0 0 0 1.0 h 1.0\n")), DataFormatError, "negative"),
    ("carmen-beam-count", _carmen(lambda t: write(
        t / "d.log", "FLASER 100 1.0 2.0 0 0 0 0 0 0 1.0 h 1.0\n")), DataFormatError, "100"),
    ("g2o-unknown-line", _g2o("VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\n"), DataFormatError,
     "VERTEX_SE3:QUAT"),
    ("g2o-field-count", _g2o("VERTEX_SE2 0 1.0 2.0\n"), DataFormatError, ":1:"),
    ("g2o-not-pd", _g2o("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\n"
                        "EDGE_SE2 0 1 1 0 0 1 0 0 -1 0 1\n"), DataFormatError,
     "positive definite"),
    ("g2o-dangling-edge", _g2o("VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 7 1 0 0 1 0 0 1 0 1\n"),
     DataFormatError, "vertex 7"),
    ("g2o-empty", _g2o("# nothing\n"), DataFormatError, "no VERTEX_SE2"),
    ("g2o-binary", _g2o(b"\x89\xff\xfe\x00\x01binary"), DataFormatError, "graph.g2o"),
    ("g2o-missing-file", _reader("pulslam.interop.g2o", "read_g2o", lambda t: t / "none.g2o"),
     DataFormatError, "none.g2o"),
    ("bag-missing", _reader("pulslam.interop.rosbag", "read_bag", lambda t: t / "none.bag"),
     DataFormatError, "none.bag"),
    ("bag-not-a-bag", _reader("pulslam.interop.rosbag", "read_bag",
                              lambda t: write(t / "fake.bag", b"#ROSBAG V2.0\ngarbage")),
     DataFormatError, "fake.bag"),
    ("tum-bad-line", _reader("pulslam.interop.tum", "read_tum",
                             lambda t: write(t / "t.txt", "0 1 2 3\n")), DataFormatError, ":1:"),
    ("tum-binary", _reader("pulslam.interop.tum", "read_tum",
                           lambda t: write(t / "t.txt", b"\xff\xfe\x00\x01")),
     DataFormatError, "t.txt"),
    # --- policies
    ("policy-missing", _reader("pulslam.explore.policy", "load_policy",
                               lambda t: t / "none.zip"), CheckpointError, "none.zip"),
    ("policy-not-a-zip", _reader("pulslam.explore.policy", "load_policy",
                                 lambda t: (write(t / "config.yaml", ""),
                                            write(t / "model.zip", b"PK\x03\x04 cut"))[1]),
     CheckpointError, "model.zip"),
]


@pytest.mark.parametrize(("call", "error", "match"),
                         [pytest.param(c, e, m, id=i) for i, c, e, m in API_CASES])
def test_api_refuses_bad_input(tmp_path: Path, call: Callable[[Path], Any],
                               error: type[Exception], match: str) -> None:
    with pytest.raises(error) as info:
        call(tmp_path)
    assert isinstance(info.value, PulslamError)
    message = str(info.value)
    assert match in message, message
    assert "\n" not in message.strip(), message


# ----------------------------------------------------------------------------- CLI cases
CLI_CASES: list[tuple[str, Callable[[Path], list[str]], str]] = [
    # pulslam (root) and usage errors
    ("root-unknown-command", lambda t: ["fly"], "fly"),
    ("explore-missing-world", lambda t: ["explore", "--out", str(t / "o")], "--world"),
    ("explore-bad-int", lambda t: ["explore", "--world", "env1", "--out", str(t / "o"),
                                   "--seed", "abc"], "--seed"),
    # worlds / show
    ("worlds-extra-arg", lambda t: ["worlds", "env1"], "env1"),
    ("show-unknown-world", lambda t: ["show", "env9", "--out", str(t / "w.png")], "env9"),
    ("show-bad-start", lambda t: ["show", "env1", "--out", str(t / "w.png"), "--start", "1,2"],
     "--start"),
    ("show-start-in-wall", lambda t: ["show", "env1", "--out", str(t / "w.png"), "--start",
                                      "-50,0,0"], "obstacle"),
    ("show-huge-png", lambda t: ["show", str(write(t / "big.png", png_header(50_000, 50_000))),
                                 "--resolution", "0.05", "--out", str(t / "w.png")],
     "limit of 25000000"),
    ("show-rosmap-missing-image", lambda t: ["show", str(ros_map(t, "gone.pgm")), "--out",
                                             str(t / "w.png")], "gone.pgm"),
    ("show-billion-laughs", lambda t: ["show", str(write(t / "lol.yaml", BILLION_LAUGHS)),
                                       "--out", str(t / "w.png")], "lol.yaml"),
    # explore
    ("explore-nan-start", lambda t: ["explore", "--world", "env1", "--out", str(t / "o"),
                                     "--start", "nan,0,0"], "--start"),
    ("explore-unknown-method", lambda t: ["explore", "--world", "env1", "--out", str(t / "o"),
                                          "--method", "dfs"], "dfs"),
    ("explore-bad-set", lambda t: ["explore", "--world", "env1", "--out", str(t / "o"),
                                   "--set", "lsd.alpha=2"], "lsd.alpha"),
    ("explore-bad-config", lambda t: ["explore", "--world", "env1", "--out", str(t / "o"),
                                      "--config", str(write(t / "c.yaml", "env: [1, 2\n"))],
     "c.yaml"),
    ("explore-python-tag", lambda t: ["explore", "--world", "env1", "--out", str(t / "o"),
                                      "--config", str(write(t / "c.yaml",
                                                            "x: !!python/name:os.system\n"))],
     "python/name"),
    ("explore-unknown-backend", lambda t: ["explore", "--world", "env1", "--out", str(t / "o"),
                                           "--backend", "hector", "--max-time", "1"], "hector"),
    ("explore-bad-max-time", lambda t: ["explore", "--world", "env1", "--out", str(t / "o"),
                                        "--backend", "oracle", "--max-time", "-1"], "--max-time"),
    ("explore-world-missing-file", lambda t: ["explore", "--world", str(t / "w.yaml"), "--out",
                                              str(t / "o"), "--backend", "oracle"], "w.yaml"),
    # slam
    ("slam-no-source", lambda t: ["slam", "--out", str(t / "o")], "exactly one"),
    ("slam-two-sources", lambda t: ["slam", "--out", str(t / "o"), "--log", "a.log", "--g2o",
                                    "b.g2o"], "exactly one"),
    ("slam-truncated-gzip", lambda t: ["slam", "--out", str(t / "o"), "--log",
                                       str(truncated_gzip_log(t))], "truncated"),
    ("slam-log-missing", lambda t: ["slam", "--out", str(t / "o"), "--log", str(t / "x.log")],
     "x.log"),
    ("slam-bad-odom-noise", lambda t: ["slam", "--out", str(t / "o"), "--log",
                                       str(write(t / "a.log", CARMEN_LOG)), "--odom-noise",
                                       "1,2"], "--odom-noise"),
    ("slam-g2o-malformed", lambda t: ["slam", "--out", str(t / "o"), "--g2o",
                                      str(write(t / "g.g2o", "EDGE_SE2 0 1 1\n"))], "g.g2o:1"),
    ("slam-g2o-missing", lambda t: ["slam", "--out", str(t / "o"), "--g2o", str(t / "n.g2o")],
     "n.g2o"),
    ("slam-g2o-binary", lambda t: ["slam", "--out", str(t / "o"), "--g2o",
                                   str(write(t / "b.g2o", b"\xff\xfe\x00\x01"))], "b.g2o"),
    ("slam-g2o-bad-method", lambda t: ["slam", "--out", str(t / "o"), "--method", "gn",
                                       "--g2o", str(write(t / "g.g2o", "VERTEX_SE2 0 0 0 0\n"
                                                          "VERTEX_SE2 1 1 0 0\n"
                                                          "EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\n"))],
     "gn"),
    ("slam-bag-missing", lambda t: ["slam", "--out", str(t / "o"), "--bag", str(t / "no.bag")],
     "no.bag"),
    ("slam-bag-garbage", lambda t: ["slam", "--out", str(t / "o"), "--bag",
                                    str(write(t / "g.bag", b"garbage" * 10))], "g.bag"),
    ("slam-existing-results", lambda t: ["slam", "--out", str(write(t / "o" / "summary.json",
                                                                    "{}").parent),
                                         "--g2o", "x.g2o"], "--force"),
    # train / plot-training (more in tests/test_train.py)
    ("train-unknown-world", lambda t: ["train", "--out", str(t / "r"), "--variant", "pul",
                                       "--world", "env9", "--backend", "oracle"], "env9"),
    ("train-unknown-backend", lambda t: ["train", "--out", str(t / "r"), "--variant", "pul",
                                         "--backend", "orb"], "orb"),
    ("train-resume-and-force", lambda t: ["train", "--out", str(t / "r"), "--resume",
                                          "--force"], "--resume"),
    ("train-bad-n-envs", lambda t: ["train", "--out", str(t / "r"), "--variant", "pul",
                                    "--n-envs", "0", "--backend", "oracle"], "n-envs"),
    ("plot-training-empty", lambda t: ["plot-training", str(write(t / "e.csv", "")), "--out",
                                       str(t / "p.png")], "e.csv"),
    # evaluate / demo (more in tests/test_evaluate.py)
    ("evaluate-unknown-method", lambda t: ["evaluate", "--out", str(t / "e"), "--methods",
                                           "frontier,astar", "--backend", "oracle"], "astar"),
    ("evaluate-trials-0", lambda t: ["evaluate", "--out", str(t / "e"), "--methods",
                                     "frontier", "--trials", "0", "--backend", "oracle"],
     "--trials"),
    ("evaluate-unknown-world", lambda t: ["evaluate", "--out", str(t / "e"), "--methods",
                                          "frontier", "--worlds", "env9", "--backend",
                                          "oracle"], "env9"),
    ("evaluate-empty-worlds", lambda t: ["evaluate", "--out", str(t / "e"), "--worlds", " , "],
     "--worlds"),
    ("evaluate-bad-policy", lambda t: ["evaluate", "--out", str(t / "e"), "--methods", "pul",
                                       "--policy", str(t / "nope.zip"), "--backend", "oracle"],
     "nope.zip"),
    ("evaluate-bad-executor", lambda t: ["evaluate", "--out", str(t / "e"), "--methods",
                                         "frontier", "--worlds", "env1", "--trials", "1",
                                         "--executor", "dask", "--backend", "oracle"], "dask"),
    ("demo-bad-max-time", lambda t: ["demo", "--out", str(t / "d"), "--max-time", "0"],
     "--max-time"),
    # record
    ("record-steps-and-time", lambda t: ["record", "--world", "env1", "--out", str(t / "b"),
                                         "--steps", "5", "--max-time", "1"], "exactly one"),
    ("record-bad-format", lambda t: ["record", "--world", "env1", "--out", str(t / "b"),
                                     "--steps", "5", "--format", "ros3"], "ros3"),
    ("record-bad-policy", lambda t: ["record", "--world", "env1", "--out", str(t / "b"),
                                     "--steps", "5", "--policy", "teleop"], "teleop"),
    ("record-zero-steps", lambda t: ["record", "--world", "env1", "--out", str(t / "b"),
                                     "--steps", "0"], "--steps"),
]


def _cli_error(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    with pytest.raises(SystemExit) as info:
        main(argv)
    captured = capsys.readouterr()
    assert info.value.code == 2, (info.value.code, captured.err)
    assert "Traceback" not in captured.err + captured.out
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("pulslam: error: "), lines[0]
    return lines[0]


@pytest.mark.parametrize(("argv", "match"),
                         [pytest.param(a, m, id=i) for i, a, m in CLI_CASES])
def test_cli_refuses_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                               argv: Callable[[Path], list[str]], match: str) -> None:
    line = _cli_error(argv(tmp_path), capsys)
    assert match in line, line


def test_cli_writes_nothing_for_refused_input(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    """A refused explore / train / evaluate / slam leaves no output folder behind."""
    for argv in (["explore", "--world", "env9", "--out", str(tmp_path / "x")],
                 ["slam", "--log", str(tmp_path / "missing.log.gz"), "--out", str(tmp_path / "s")],
                 ["slam", "--g2o", str(tmp_path / "missing.g2o"), "--out", str(tmp_path / "g")],
                 ["slam", "--bag", str(tmp_path / "missing.bag"), "--out", str(tmp_path / "b")],
                 ["train", "--out", str(tmp_path / "t"), "--variant", "pul", "--world",
                  "env9", "--backend", "oracle"],
                 ["evaluate", "--out", str(tmp_path / "e"), "--worlds", "env9", "--methods",
                  "frontier", "--backend", "oracle"]):
        _cli_error(argv, capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_case_count() -> None:
    """The table is at least the 40 cases issue 10 asks for (it holds far more)."""
    assert len(API_CASES) + len(CLI_CASES) >= 40
    assert len({c[0] for c in API_CASES}) == len(API_CASES)
    assert len({c[0] for c in CLI_CASES}) == len(CLI_CASES)


# ------------------------------------------------------------------- the real console script
SUBPROCESS_CASES = ["show-huge-png", "explore-python-tag",
                    "slam-g2o-binary"]


@pytest.mark.parametrize("case", SUBPROCESS_CASES)
def test_cli_subprocess_no_traceback(tmp_path: Path, case: str) -> None:
    argv, match = next((a, m) for i, a, m in CLI_CASES if i == case)
    proc = subprocess.run([sys.executable, "-m", "pulslam.cli", *argv(tmp_path)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pulslam: error: "), proc.stderr
    assert match in lines[0]


def test_carmen_gzip_bomb_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A gzip that inflates past the log limit is refused after reading limit + 1 bytes (the
    limit, 1 GiB, is lowered here so the test inflates only 1 MiB)."""
    import pulslam.slam.carmen as carmen

    assert carmen.MAX_LOG_BYTES == 1 << 30
    monkeypatch.setattr(carmen, "MAX_LOG_BYTES", 1 << 20)
    bomb = write(tmp_path / "bomb.gz", gzip.compress(b"#" * (8 << 20), compresslevel=9))
    assert bomb.stat().st_size < 64 << 10
    with pytest.raises(DataFormatError, match=r"bomb\.gz: CARMEN log larger than the limit"):
        carmen.read_carmen(bomb)
    plain = write(tmp_path / "big.log", b"#" * ((1 << 20) + 10))
    with pytest.raises(DataFormatError, match="larger than the limit"):
        carmen.read_carmen(plain)


def test_results_error_names_the_folder(tmp_path: Path) -> None:
    from pulslam.commands._common import prepare_out_dir

    target = write(tmp_path / "file", "x")
    with pytest.raises(ResultsError, match="not a folder"):
        prepare_out_dir(target, "metrics.json", force=False)

"""Trust: hostile inputs to the command line, one regression test per class of defect.

Every hostile file is built in ``tmp_path``. A refused input must give exit status 2 and one
line ``pulslam: error: …`` naming the file, field or value, and must leave nothing written or
lost; an input the library repairs (a damaged episode in a results folder) must be named in a
warning and redone.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from pulslam.cli import main
from pulslam.errors import CheckpointError, ConfigError, DataFormatError, ResultsError

SHIPPED = Path(__file__).resolve().parents[1] / "pulslam" / "policies" / "full"

ROOM = """\
name: room
resolution: 0.05
bounds: {xmin: 0, ymin: 0, xmax: 4, ymax: 4, wall_thickness: 0.1}
circles: [{center: [2.0, 2.0], radius: 0.3}]
starts: [[0.8, 0.8, 0.0]]
t_max: 60
"""


def _refused(argv: list[str], capsys: pytest.CaptureFixture[str], *fragments: str) -> str:
    """Run the CLI; assert exit 2 with one error line holding every fragment; return it."""
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = [line for line in capsys.readouterr().err.strip().splitlines() if line]
    assert len(err) == 1, err
    assert err[0].startswith("pulslam: error: ")
    for fragment in fragments:
        assert fragment in err[0], (fragment, err[0])
    return err[0]


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def _strict_json(path: Path) -> object:
    def refuse(token: str) -> None:
        raise AssertionError(f"{path}: non-strict JSON token {token}")

    return json.loads(path.read_text(encoding="utf-8"), parse_constant=refuse)


# ------------------------------------------------------------------------------ YAML (9, 10, 18)
@pytest.mark.parametrize(("override", "fragment"), [
    pytest.param("lsd.alpha=2001-02-30", "lsd.alpha", id="invalid-date"),
    pytest.param("lsd.alpha=2001-02-03 10:00:00", "lsd.alpha", id="timestamp"),
    pytest.param("lsd.omega=" + "9" * 5001, "5001 digits", id="int-5001-digits"),
    pytest.param("sim.dt=.inf", "sim.dt", id="inf"),
    pytest.param("sim.dt=.nan", "sim.dt", id="nan"),
    pytest.param("sim.dt=-.inf", "sim.dt", id="minus-inf"),
    pytest.param("reward.eta=1.0e+999", "reward.eta", id="overflow-to-inf"),
    pytest.param("sim.dt=true", "boolean", id="bool-as-float"),
    pytest.param("lsd.omega=yes", "boolean", id="yaml11-bool-as-int"),
    pytest.param("slam.grid.resolution=1e-300", "max_cells", id="grid-resolution-tiny"),
    pytest.param("slam.grid.initial_size=1e5", "max_cells", id="grid-initial-size-huge"),
])
def test_hostile_config_values_are_one_line(override: str, fragment: str, tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    _refused(["explore", "--world", "env1", "--backend", "oracle", "--max-time", "2",
              "--set", override, "--out", str(out)], capsys, fragment)
    assert not out.exists()


def test_config_file_with_a_repeated_key_is_refused(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text("lsd:\n  alpha: 0.9\n  alpha: 0.5\n")
    _refused(["explore", "--world", "env1", "--backend", "oracle", "--config", str(cfg),
              "--out", str(tmp_path / "o")], capsys, "cfg.yaml", "line 3", "'alpha'", "twice")


def test_yaml_merge_keys_may_still_override(tmp_path: Path) -> None:
    """Overriding a merged key is YAML, not a repeated key."""
    from pulslam.yamlio import load_yaml_text

    assert load_yaml_text("a: &a {x: 1, y: 2}\nb:\n  <<: *a\n  x: 3\n")["b"] == {"x": 3, "y": 2}


def test_big_integer_in_any_yaml_is_a_config_error() -> None:
    from pulslam.yamlio import load_yaml_text

    with pytest.raises(ConfigError, match="digits"):
        load_yaml_text("x: " + "1" * 5001)
    assert load_yaml_text("x: 2001-02-30") == {"x": "2001-02-30"}  # dates stay strings


# ----------------------------------------------------------------------------- worlds (8, 18-20)
@pytest.mark.parametrize(("text", "fragments"), [
    pytest.param(ROOM + "polygons:\n  - points: [[1e308, 1e308], [-1e308, 1e308], [0, -1e308]]\n",
                 ("polygons[0].points[0][0]", "1e+308"), id="polygon-1e308"),
    pytest.param(ROOM + "circles: [{center: [1, 1], radius: 0.2}]\n",
                 ("'circles'", "twice"), id="duplicate-key"),
    pytest.param(ROOM.replace("resolution: 0.05", "resolution: 0.05\nresolution: 0.5"),
                 ("'resolution'", "twice"), id="duplicate-resolution"),
    pytest.param(ROOM.replace("resolution: 0.05", "resolution: true"),
                 ("resolution", "boolean true"), id="resolution-true"),
    pytest.param(ROOM.replace("wall_thickness: 0.1", "wall_thickness: 0.02"),
                 ("wall_thickness 0.02", "thinner than the resolution"), id="outer-wall-thin"),
    pytest.param(ROOM.replace("xmax: 4", "xmax: .inf"), ("bounds.xmax",), id="bounds-inf"),
    pytest.param(ROOM.replace("t_max: 60", "t_max: 2001-02-30"), ("t_max",), id="date"),
])
def test_hostile_world_files_are_one_line(text: str, fragments: tuple[str, ...], tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    world = tmp_path / "w.yaml"
    world.write_text(text)
    _refused(["show", str(world), "--out", str(tmp_path / "w.png")], capsys, "w.yaml",
             *fragments)
    _refused(["explore", "--world", str(world), "--backend", "oracle", "--out",
              str(tmp_path / "o")], capsys, "w.yaml")
    assert not (tmp_path / "w.png").exists() and not (tmp_path / "o").exists()


def test_outer_wall_at_the_resolution_is_accepted(tmp_path: Path) -> None:
    from pulslam.sims import load_world

    world = tmp_path / "w.yaml"
    world.write_text(ROOM.replace("wall_thickness: 0.1", "wall_thickness: 0.05"))
    # Inside the 4 m × 4 m room only: less than its 16 m² (footprint and the pillar take the
    # rest); a leaking outer wall would add the outside.
    assert 12.0 < load_world(world).free_area < 16.0


# --------------------------------------------------------------------------------- show (3)
def test_show_never_overwrites_without_force_nor_its_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    world = tmp_path / "victim.yaml"
    world.write_text(ROOM)
    existing = tmp_path / "existing.png"
    existing.write_bytes(b"user's picture")
    _refused(["show", str(world), "--out", str(world)], capsys, "victim.yaml")
    _refused(["show", str(world), "--out", str(world), "--force"], capsys, "victim.yaml")
    _refused(["show", str(world), "--out", str(existing)], capsys, "exists", "--force")
    _refused(["show", str(world), "--out", str(tmp_path / "x.jpgz")], capsys, ".jpgz", ".png")
    assert world.read_text() == ROOM and existing.read_bytes() == b"user's picture"
    assert not (tmp_path / "x.jpgz").exists()
    main(["show", str(world), "--out", str(existing), "--force"])
    assert existing.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    main(["show", str(world), "--out", str(tmp_path / "w.svg")])
    assert (tmp_path / "w.svg").read_text().lstrip().startswith("<?xml")


def test_show_refuses_to_overwrite_the_image_of_a_ros_map(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from PIL import Image

    Image.fromarray(np.full((40, 40), 254, dtype=np.uint8)).save(tmp_path / "map.png")
    (tmp_path / "map.yaml").write_text("image: map.png\nresolution: 0.1\norigin: [0, 0, 0]\n"
                                       "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n")
    before = (tmp_path / "map.png").read_bytes()
    _refused(["show", str(tmp_path / "map.yaml"), "--out", str(tmp_path / "map.png"), "--force"],
             capsys, "input")
    assert (tmp_path / "map.png").read_bytes() == before


# ------------------------------------------------------------------------- explore (6, 21, 24)
def test_explore_refuses_a_folder_of_user_files(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    user = tmp_path / "userdir"
    user.mkdir()
    (user / "map.png").write_bytes(b"mine")
    _refused(["explore", "--world", "env1", "--backend", "oracle", "--max-time", "2", "--out",
              str(user)], capsys, "userdir", "not empty", "--force")
    assert _snapshot(user) == {"map.png": b"mine"}


@pytest.mark.parametrize("args", [
    pytest.param(["--start", "100,100,0"], id="start-off-map"),
    pytest.param(["--max-time", "-1"], id="max-time-negative"),
    pytest.param(["--max-time", "nan"], id="max-time-nan"),
    pytest.param(["--seed", "-1"], id="seed-negative"),
])
def test_refused_explore_leaves_no_folder(args: list[str], tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "new" / "out"
    _refused(["explore", "--world", "env1", "--backend", "oracle", "--out", str(out), *args],
             capsys)
    assert not out.exists()


def test_every_json_written_is_strict(tmp_path: Path) -> None:
    from pulslam.atomic import write_json

    write_json(tmp_path / "a.json", {"nan": float("nan"), "inf": [np.inf, np.float32(-np.inf)],
                                     "array": np.array([1.0, np.nan]), "ok": 1.5})
    assert _strict_json(tmp_path / "a.json") == {"nan": None, "inf": [None, None],
                                                 "array": [1.0, None], "ok": 1.5}
    main(["explore", "--world", "env1", "--backend", "odometry", "--max-time", "1", "--out",
          str(tmp_path / "e")])
    _strict_json(tmp_path / "e" / "metrics.json")


# ------------------------------------------------------------------------------- g2o (13, 23)
@pytest.mark.parametrize(("text", "fragments"), [
    pytest.param("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 99999999999999999999 1 0 0\n"
                 "EDGE_SE2 0 99999999999999999999 1 0 0 1 0 0 1 0 1\n",
                 ("g.g2o:2", "99999999999999999999", "larger than"), id="vertex-id-65-bits"),
    pytest.param("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 " + "7" * 5000 + " 1 0 0\n",
                 ("g.g2o:2", "larger than"), id="vertex-id-5000-digits"),
    pytest.param("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nEDGE_SE2 0 1 1e300 0 0 1 0 0 1 0 1\n",
                 ("g.g2o:3", "1e300"), id="edge-dx-1e300"),
    pytest.param("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nEDGE_SE2 0 1 1 0 0 1e300 0 0 1 0 1\n",
                 ("g.g2o:3", "1e300"), id="information-1e300"),
    pytest.param("VERTEX_SE2 0 1e300 0 0\nVERTEX_SE2 1 1 0 0\nEDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\n",
                 ("g.g2o:1", "1e300"), id="vertex-x-1e300"),
])
def test_hostile_g2o_files_are_one_line(text: str, fragments: tuple[str, ...], tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    graph = tmp_path / "g.g2o"
    graph.write_text(text)
    out = tmp_path / "out"
    _refused(["slam", "--g2o", str(graph), "--out", str(out)], capsys, *fragments)
    assert not out.exists()


# ---------------------------------------------------------------------------- zip bomb (2, 24)
def _policy_bomb(folder: Path, inflated: int = 1 << 30) -> Path:
    """The shipped policy with ``policy.pth`` replaced by ``inflated`` zero bytes, deflated
    while streaming (about 1 MB on disk for 1 GiB; nothing of that size is ever in memory)."""
    folder.mkdir(parents=True, exist_ok=True)
    bomb = folder / "model.zip"
    chunk = bytes(1 << 20)
    with zipfile.ZipFile(SHIPPED / "model.zip") as zin, \
            zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as zout:
        for item in zin.infolist():
            if item.filename != "policy.pth":
                zout.writestr(item.filename, zin.read(item.filename))
        with zout.open("policy.pth", "w", force_zip64=True) as handle:
            for _ in range(inflated // len(chunk)):
                handle.write(chunk)
    shutil.copy(SHIPPED / "config.yaml", folder / "config.yaml")
    return bomb


@pytest.fixture(scope="module")
def bomb(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _policy_bomb(tmp_path_factory.mktemp("bomb") / "policy")


def test_policy_zip_bomb_is_refused_before_inflating(bomb: Path) -> None:
    from pulslam.explore.policy import load_policy

    assert bomb.stat().st_size < 8 << 20
    with pytest.raises(CheckpointError, match=r"policy\.pth.*(inflates|compressed)"):
        load_policy(bomb)


def test_policy_zip_bomb_costs_no_memory_and_prints_one_line(bomb: Path, tmp_path: Path) -> None:
    """In a fresh process: one error line, no torch warning, and the peak memory stays far
    below the 1 GiB the member would inflate to."""
    # VmHWM (peak RSS of this process's own memory map): getrusage's ru_maxrss survives exec on
    # Linux, so it would report the (large) pytest parent that forked the child
    code = ("import sys\n"
            "from pulslam.cli import main\n"
            "try:\n"
            "    main(sys.argv[1:])\n"
            "finally:\n"
            "    hwm = [ln for ln in open('/proc/self/status') if ln.startswith('VmHWM')]\n"
            "    print(hwm[0].split()[1], file=sys.stdout)\n")
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    proc = subprocess.run([sys.executable, "-c", code, "explore", "--world", "env1",
                           "--method", "policy", "--policy", str(bomb), "--backend", "oracle",
                           "--out", str(tmp_path / "o")],
                          capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0, proc.stderr
    assert proc.stderr.startswith("pulslam: error: ") and "policy.pth" in proc.stderr
    peak_kib = int(proc.stdout.strip().splitlines()[-1])
    assert peak_kib < 900 * 1024  # KiB: a read of the member would need over 1 GiB
    assert not (tmp_path / "o").exists()


def test_refused_policy_weights_print_no_torch_warning(tmp_path: Path) -> None:
    """A ``policy.pth`` holding a pickle is refused with one line, nothing before it."""
    import pickle

    folder = tmp_path / "evil"
    folder.mkdir()
    with zipfile.ZipFile(SHIPPED / "model.zip") as zin, \
            zipfile.ZipFile(folder / "model.zip", "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            zout.writestr(item.filename, pickle.dumps({"x": 1}) if item.filename == "policy.pth"
                          else data)
    shutil.copy(SHIPPED / "config.yaml", folder / "config.yaml")
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    proc = subprocess.run([sys.executable, "-m", "pulslam.cli", "explore", "--world", "env1",
                           "--method", "policy", "--policy", str(folder), "--backend", "oracle",
                           "--out", str(tmp_path / "o")],
                          capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("pulslam: error: "), \
        proc.stderr


def test_safe_zip_reader_limits(tmp_path: Path) -> None:
    from pulslam import safezip

    path = tmp_path / "z.zip"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("small", bytes(1000))  # 1000:1 but small: fine
        z.writestr("ratio", bytes(4 << 20))  # 4 MiB of zeros: over the ratio limit
        z.writestr("plain", os.urandom(2 << 20))
    assert safezip.read_member(path, "small") == bytes(1000)
    assert len(safezip.read_member(path, "plain")) == 2 << 20
    with pytest.raises(CheckpointError, match="compressed"):
        safezip.read_member(path, "ratio")
    with pytest.raises(CheckpointError, match="no 'missing' member"):
        safezip.read_member(path, "missing")
    path.write_bytes(path.read_bytes()[:200])
    with pytest.raises(CheckpointError):
        safezip.read_member(path, "small")


# ------------------------------------------------------------------------ plot-training (17)
def test_plot_training_on_a_csv_that_is_not_utf8(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    csv_path = tmp_path / "episodes.csv"
    csv_path.write_bytes(b"variant,seed\n\xff\xfe\x00bad\n")
    _refused(["plot-training", str(csv_path), "--out", str(tmp_path / "p.png")], capsys,
             "episodes.csv", "UTF-8")
    with pytest.raises(DataFormatError, match="UTF-8"):
        from pulslam.training.episodes import read_episodes

        read_episodes(csv_path)


# ------------------------------------------------------------------------- output folders (7)
def test_folder_lock_names_its_holder_and_a_dead_holder_is_taken_over(tmp_path: Path) -> None:
    import socket

    from pulslam.outputs import LOCK_FILE, FolderLock

    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (tmp_path / LOCK_FILE).write_text(json.dumps(
            {"pid": holder.pid, "host": socket.gethostname(), "started": "2026-12-17T10:00:00"}))
        with pytest.raises(ResultsError, match=rf"in use by process {holder.pid} on host"):
            FolderLock(tmp_path).acquire()
    finally:
        holder.kill()
        holder.wait()
    with FolderLock(tmp_path):  # its holder is gone: taken over
        assert json.loads((tmp_path / LOCK_FILE).read_text())["pid"] == os.getpid()
    assert not (tmp_path / LOCK_FILE).exists()
    (tmp_path / LOCK_FILE).write_text(json.dumps({"pid": 1, "host": "elsewhere"}))
    with pytest.raises(ResultsError, match="host elsewhere"):
        FolderLock(tmp_path).acquire()  # another host's lock is respected


def test_output_folder_kinds() -> None:
    import tempfile

    from pulslam.outputs import RESULTS_MARKER, check_output_folder, claim_output_folder

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "r"
        assert check_output_folder(folder, "explore", False) is False
        claim_output_folder(folder, "explore")
        assert json.loads((folder / RESULTS_MARKER).read_text())["kind"] == "explore"
        assert check_output_folder(folder, "explore", False) is True
        with pytest.raises(ResultsError, match="holds explore results, not evaluate"):
            check_output_folder(folder, "evaluate", True)
        (Path(tmp) / "file").write_text("x")
        with pytest.raises(ResultsError, match="not a folder"):
            check_output_folder(Path(tmp) / "file", "explore", True)


def test_logging_warnings_reach_the_terminal_without_configuration() -> None:
    """The library's warnings (skipped checkpoints, redone episodes) use ``logging``; with no
    handler configured Python prints WARNING records as their bare message."""
    assert logging.lastResort is not None and logging.lastResort.level <= logging.WARNING

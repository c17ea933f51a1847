"""Plugins by entry points: the example package of ``examples/pulslam-example-plugin``.

The package is installed for the tests as a real distribution: its module plus a
``.dist-info`` (METADATA and the ``entry_points.txt`` generated from its ``pyproject.toml``)
in a temporary folder put on ``sys.path`` (in-process tests) or ``PYTHONPATH`` (the CLI and
its worker processes). Nothing registers the names in code: every process finds them through
``importlib.metadata``.
"""

from __future__ import annotations

import csv
import importlib
import json
import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from pulslam.errors import PluginError, UnknownNameError

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "pulslam-example-plugin"
DIST = "pulslam_example_plugin-0.1.0.dist-info"


def _entry_points_txt(pyproject: Path) -> str:
    tomllib = pytest.importorskip("tomllib")
    groups = tomllib.loads(pyproject.read_text())["project"]["entry-points"]
    return "".join(
        f"[{group}]\n" + "".join(f"{name} = {target}\n" for name, target in eps.items()) + "\n"
        for group, eps in groups.items()
    )


def install_dist(site: Path, package: Path, pyproject: Path, dist: str, name: str) -> Path:
    """Copy ``package`` into ``site`` with a ``dist`` folder declaring ``pyproject``'s entry
    points, as ``pip install`` would lay it out."""
    site.mkdir(parents=True, exist_ok=True)
    if package.is_dir():
        shutil.copytree(package, site / package.name)
    meta = site / dist
    meta.mkdir()
    version = dist.removesuffix(".dist-info").split("-")[1]
    (meta / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n")
    (meta / "entry_points.txt").write_text(_entry_points_txt(pyproject))
    return site


@pytest.fixture(scope="module")
def plugin_site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder holding the installed example plugin distribution."""
    return install_dist(tmp_path_factory.mktemp("site"), EXAMPLE / "pulslam_example_plugin",
                        EXAMPLE / "pyproject.toml", DIST, "pulslam-example-plugin")


@pytest.fixture
def on_path(plugin_site: Path) -> Iterator[Path]:
    """``plugin_site`` on ``sys.path`` for one test; registries cleaned afterwards."""
    from pulslam.explore import base as explore_base
    from pulslam.slam import base as slam_base

    sys.path.insert(0, str(plugin_site))
    importlib.invalidate_caches()
    try:
        yield plugin_site
    finally:
        sys.path.remove(str(plugin_site))
        importlib.invalidate_caches()
        slam_base._BACKENDS.pop("example-deadreckoning", None)
        explore_base._EXPLORERS.pop("example-bumper", None)
        for mod in [m for m in sys.modules if m.startswith("pulslam_example_plugin")]:
            del sys.modules[mod]


def _cli(args: list[str], site: Path, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(site)])}
    return subprocess.run(
        [sys.executable, "-c", "from pulslam.cli import main; main()", *args],
        env=env, cwd=cwd, capture_output=True, text=True, timeout=600,
    )


# ----------------------------------------------------------------------------- in process
def test_plugin_names_are_listed_without_importing_them(on_path: Path) -> None:
    from pulslam.explore.base import explorer_names
    from pulslam.plugins import list_plugins
    from pulslam.slam.base import backend_names

    rows = {(p.kind, p.name): p for p in list_plugins()}
    assert rows[("backends", "example-deadreckoning")].distribution == (
        "pulslam-example-plugin 0.1.0")
    assert rows[("worlds", "example-box")].target == "pulslam_example_plugin.worlds:load_box"
    assert "pulslam_example_plugin.backend" not in sys.modules
    assert "example-deadreckoning" in backend_names() and "gtsam" in backend_names()
    assert {"example-bumper", "frontier", "rrt"} <= set(explorer_names())


def test_plugin_backend_meets_the_contract(on_path: Path) -> None:
    from pulslam.slam.base import check_backend, contract_drive, make_backend

    backend = make_backend("example-deadreckoning")
    assert type(backend).__name__ == "DeadReckoningBackend"
    check_backend(backend)  # the default drive: raises SlamError listing any violation
    # Dead reckoning: the pose is the odometry composed, the covariance grows with motion.
    start, steps = contract_drive()
    backend.reset(start)
    pose = np.asarray(start, dtype=np.float64)
    from pulslam.types import compose

    for scan, odom, truth in steps:
        est = backend.update(scan, odom, truth)
        pose = compose(pose, np.asarray(odom.delta))
    np.testing.assert_allclose(est.pose, pose, atol=1e-12)
    moved = sum(np.hypot(o.delta[0], o.delta[1]) + abs(o.delta[2]) for _, o, _ in steps)
    np.testing.assert_allclose(np.diag(est.covariance)[0], 1e-6 + 1e-3 * moved, rtol=1e-9)


def test_plugin_world_family_and_its_errors(on_path: Path) -> None:
    from pulslam.errors import WorldError
    from pulslam.sims import load_world

    world = load_world("example-box:4")
    assert world.name == "example-box:4"
    assert world.occupancy.shape == (80, 80)  # 4 m at 0.05 m per cell
    # 3.8 m × 3.8 m inside the 0.1 m walls, less the 0.25 m pillar (area ≈ π·0.25²)
    assert world.free_area == pytest.approx(3.8 * 3.8 - np.pi * 0.25**2, abs=0.1)
    with pytest.raises(WorldError, match=r"SIZE must be in \[3, 20\] m, got 50"):
        load_world("example-box:50")
    with pytest.raises(UnknownNameError, match="plugin worlds: example-box"):
        load_world("no-such-world")


def test_unknown_names_list_builtins_and_installed_plugins(on_path: Path) -> None:
    from pulslam.explore.base import make_explorer
    from pulslam.slam.base import make_backend

    with pytest.raises(UnknownNameError) as err:
        make_backend("nope")
    assert "built in: gtsam, odometry, oracle" in str(err.value)
    assert "installed plugins: example-deadreckoning (pulslam-example-plugin 0.1.0)" in str(
        err.value)
    with pytest.raises(UnknownNameError, match=r"example-bumper \(pulslam-example-plugin"):
        make_explorer("nope")


def test_without_plugins_the_error_says_where_they_would_come_from() -> None:
    from pulslam.slam.base import make_backend

    with pytest.raises(UnknownNameError, match=r"no plugins installed.*'pulslam\.backends'"):
        make_backend("example-deadreckoning")


def test_a_broken_plugin_names_its_distribution(tmp_path: Path) -> None:
    pyproject = tmp_path / "pyproject.toml"
    pyproject.write_text('[project.entry-points."pulslam.backends"]\n'
                         'broken = "no_such_module_xyz:Backend"\n')
    site = install_dist(tmp_path / "site", tmp_path / "absent", pyproject,
                        "broken_plugin-2.0.dist-info", "broken-plugin")
    sys.path.insert(0, str(site))
    importlib.invalidate_caches()
    try:
        from pulslam.slam.base import make_backend

        with pytest.raises(PluginError, match=r"'broken' \(no_such_module_xyz:Backend, from "
                           r"broken-plugin 2.0\) failed to load: ModuleNotFoundError"):
            make_backend("broken")
    finally:
        sys.path.remove(str(site))
        importlib.invalidate_caches()


# ------------------------------------------------------------------ CLI and worker processes
def test_cli_explore_runs_plugin_backend_explorer_and_world(plugin_site: Path,
                                                            tmp_path: Path) -> None:
    out = tmp_path / "run"
    done = _cli(["explore", "--world", "example-box:6", "--backend", "example-deadreckoning",
                 "--method", "example-bumper", "--out", str(out)], plugin_site, tmp_path)
    assert done.returncode == 0, done.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert (metrics["world"], metrics["backend"], metrics["method"]) == (
        "example-box:6", "example-deadreckoning", "example-bumper")
    assert metrics["termination_reason"] == "done"  # the explorer's own end, 400 steps
    assert metrics["steps"] == 400 and metrics["collisions"] == 0


def _evaluate_rows(site: Path, out: Path, jobs: int, methods: str) -> list[tuple[str, ...]]:
    done = _cli(["evaluate", "--worlds", "example-box:5", "--methods", methods, "--trials",
                 "2", "--jobs", str(jobs), "--backend", "example-deadreckoning", "--max-time",
                 "20", "--out", str(out)], site, out.parent)
    assert done.returncode == 0, done.stderr
    with (out / "episodes.csv").open() as handle:
        return sorted((r["method"], r["trial"], r["steps"], r["completeness"],
                       r["termination_reason"]) for r in csv.DictReader(handle))


def test_cli_evaluate_jobs_2_finds_plugins_in_spawned_workers(plugin_site: Path,
                                                             tmp_path: Path) -> None:
    rows = _evaluate_rows(plugin_site, tmp_path / "jobs2", 2, "example-bumper")
    # Both trials ran in "spawn" workers (fresh interpreters) to the 20 s cap: 100 steps.
    assert [(m, t, s, why) for m, t, s, _, why in rows] == [
        ("example-bumper", "0", "100", "timeout"), ("example-bumper", "1", "100", "timeout")]
    assert all(float(c) > 0.3 for _, _, _, c, _ in rows)


@pytest.mark.slow
def test_evaluate_with_plugins_is_the_same_in_1_or_2_processes(plugin_site: Path,
                                                               tmp_path: Path) -> None:
    methods = "example-bumper,frontier"
    assert _evaluate_rows(plugin_site, tmp_path / "a", 2, methods) == _evaluate_rows(
        plugin_site, tmp_path / "b", 1, methods)


def test_cli_unknown_backend_is_one_line_listing_plugins(plugin_site: Path,
                                                         tmp_path: Path) -> None:
    done = _cli(["explore", "--world", "env1", "--backend", "nope", "--out",
                 str(tmp_path / "x")], plugin_site, tmp_path)
    assert done.returncode == 2
    assert done.stderr.startswith("pulslam: error: unknown SLAM backend 'nope'; built in:")
    assert "example-deadreckoning (pulslam-example-plugin 0.1.0)" in done.stderr
    assert "Traceback" not in done.stderr and not (tmp_path / "x").exists()


@pytest.mark.slow
def test_subproc_vec_env_workers_build_plugin_backend_and_world(plugin_site: Path,
                                                                tmp_path: Path) -> None:
    script = (
        "from stable_baselines3.common.vec_env import SubprocVecEnv\n"
        "from pulslam.env import ExplorationEnv\n"
        "def make():\n"
        "    return ExplorationEnv(world='example-box:5', backend='example-deadreckoning')\n"
        "if __name__ == '__main__':\n"
        "    venv = SubprocVecEnv([make, make], start_method='forkserver')\n"
        "    venv.seed(3)\n"
        "    obs = venv.reset()\n"
        "    for _ in range(3):\n"
        "        obs, _, _, _ = venv.step([0, 0])\n"
        "    names = venv.env_method('get_wrapper_attr', 'run')\n"
        "    print(sorted({type(r.backend).__name__ for r in names}), obs['coverage'].shape)\n"
        "    venv.close()\n"
    )
    path = tmp_path / "vec.py"
    path.write_text(script)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(plugin_site)])}
    done = subprocess.run([sys.executable, str(path)], env=env, cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == "['DeadReckoningBackend'] (2, 1)"

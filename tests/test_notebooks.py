"""Execute every notebook in ``notebooks/`` with its small default parameters.

Each notebook runs top to bottom in a fresh ``python3`` kernel (the one of this interpreter's
environment), from a copy in a temporary working folder so that nothing it writes lands in the
repository, with ``MPLBACKEND=Agg``; notebooks with an ``OUT`` parameter get a cell after their
parameters cell pointing it into that folder (as papermill injects parameters). Any error
fails the test. Each notebook leaves a ``RESULTS`` dict in its namespace; an injected final cell
prints it as JSON and the test asserts a few of its values, so a notebook that runs but computes
nonsense fails too.

The committed notebooks carry no outputs (diffs stay reviewable) and start with a code cell
tagged ``parameters``.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path
from typing import Any

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NOTEBOOK_DIR = Path(__file__).resolve().parent.parent / "notebooks"
NOTEBOOKS = sorted(p.name for p in NOTEBOOK_DIR.glob("*.ipynb"))
CELL_TIMEOUT = 300  # seconds per cell
MARKER = "RESULTS_JSON="

INJECTED = f"""
import json as _json
print({MARKER!r} + _json.dumps(RESULTS, default=float))
"""


def _read(name: str) -> Any:
    return nbformat.read(NOTEBOOK_DIR / name, as_version=4)


def execute(name: str, workdir: Path, monkeypatch: pytest.MonkeyPatch) -> dict[str, Any]:
    """Run notebook ``name`` in ``workdir``; return its ``RESULTS`` dict."""
    copy = workdir / name
    shutil.copy(NOTEBOOK_DIR / name, copy)
    nb = nbformat.read(copy, as_version=4)
    at = next(i for i, c in enumerate(nb.cells) if "parameters" in c.metadata.get("tags", []))
    if "OUT = " in nb.cells[at].source:  # artefacts into pytest's tmp folder (papermill-style)
        nb.cells.insert(at + 1, nbformat.v4.new_code_cell(f"OUT = {str(workdir / 'out')!r}"))
    nb.cells.append(nbformat.v4.new_code_cell(INJECTED))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    client = nbclient.NotebookClient(
        nb,
        timeout=CELL_TIMEOUT,
        kernel_name="python3",
        resources={"metadata": {"path": str(workdir)}},
    )
    client.execute()
    for output in nb.cells[-1].get("outputs", []):
        text = output.get("text", "")
        for line in text.splitlines():
            if line.startswith(MARKER):
                return json.loads(line[len(MARKER):])
    raise AssertionError(f"{name}: the injected cell printed no RESULTS")


def test_notebooks_exist() -> None:
    assert sorted(CHECKS) == NOTEBOOKS, "every notebook needs a RESULTS check in this file"
    assert (NOTEBOOK_DIR / "README.md").is_file()


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_committed_without_outputs_and_with_parameters_cell(name: str) -> None:
    nb = _read(name)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code, f"{name} has no code cells"
    assert "parameters" in code[0].get("metadata", {}).get("tags", []), (
        f"{name}: the first code cell must be tagged 'parameters'"
    )
    for i, cell in enumerate(code):
        assert not cell.get("outputs"), f"{name}: code cell {i} is committed with outputs"
        assert cell.get("execution_count") is None, f"{name}: code cell {i} has a count"
    assert "RESULTS" in code[-1].source, f"{name}: the last cell must define RESULTS"


def _check_01(r: dict[str, Any]) -> None:
    assert r["steps"] > 0
    assert r["criteria_ordered"] is True  # D ≤ A ≤ E on every step
    # dead reckoning transports Σ by the adjoint (det 1) and adds Q: D-opt cannot fall
    assert r["d_opt_never_fell_between_anchor_changes"] is True
    assert 19.0 < r["tanh_x_sat"] < 19.1  # float64 tanh rounds to 1.0 from x ≈ 19.06
    for fraction in r["eta1_saturated_fraction"].values():
        assert 0.0 <= fraction <= 1.0
    assert r["ate_m"] >= 0 and r["ate_no_loop_closure_m"] >= 0
    assert -1.0 <= r["log_d_opt_correlation"] <= 1.0


def _check_02(r: dict[str, Any]) -> None:
    backends = r["backends"]
    assert {"oracle", "odometry", "gtsam (kiss_icp)"} <= set(backends)
    assert backends["oracle"]["ate_m"] == 0.0  # the oracle reports the true pose
    assert backends["odometry"]["ate_m"] > 0.0
    assert r["max_true_path_difference_m"] == 0.0  # the same drive for every backend
    for b in backends.values():
        assert 0.0 < b["completeness"] <= 1.0
        assert b["ms_per_step"] > 0.0


def _check_03(r: dict[str, Any]) -> None:
    for variant in ("full", "baseline"):
        assert r["trained_timesteps"][variant] >= r["timesteps_requested"]
    assert set(r["evaluated_methods"]) == {"frontier", "rrt", "pul", "dasl"}
    for row in r["table"]:
        assert 0.0 <= row["completeness_mean"] <= 100.0


def _check_04(r: dict[str, Any]) -> None:
    assert r["scans"] >= 2
    for key in ("ate_rmse_aligned_m", "ate_rmse_anchored_m", "odometry_ate_rmse_aligned_m",
                "odometry_ate_rmse_anchored_m"):
        assert math.isfinite(r[key]) and r[key] >= 0.0
    # a rigid fit can only lower the RMS error of the anchored trajectory
    assert r["ate_rmse_aligned_m"] <= r["ate_rmse_anchored_m"] + 1e-9
    assert r["odometry_reproduced"] is True  # drift_increments re-draws the runner's odometry
    assert r["keyframes"] >= 1


CHECKS = {
    "01_uncertainty_effects.ipynb": _check_01,
    "02_swap_slam_backends.ipynb": _check_02,
    "03_train_and_evaluate.ipynb": _check_03,
    "04_real_data.ipynb": _check_04,
}


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_runs(name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    results = execute(name, tmp_path, monkeypatch)
    CHECKS[name](results)

"""The shipped ``pul`` policy reproduces its committed Table 2 episode exactly."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from pulslam.cli import main

# the pul rows of Table 2 as the README reports them (shield rules, window ambiguity refusal)
TABLE2 = (Path(__file__).resolve().parents[1] / "results" / "table2-4a6bb53"
          / "episodes.csv")


def _row(path: Path, world: str, method: str, trial: int) -> dict[str, str]:
    with path.open(newline="", encoding="utf-8") as fh:
        for row in csv.DictReader(fh):
            if (row["world"], row["method"], int(row["trial"])) == (world, method, trial):
                return row
    raise AssertionError(f"{path} has no row {world}/{method}/{trial}")


@pytest.mark.skipif(not TABLE2.is_file(), reason="the Table 2 results are not in this checkout")
def test_pul_reproduces_its_env2_table2_episode(tmp_path: Path) -> None:
    main(["evaluate", "--worlds", "env2", "--methods", "pul", "--trials", "1", "--seed", "0",
          "--backend", "gtsam", "--jobs", "1", "--out", str(tmp_path / "e")])
    got = _row(tmp_path / "e" / "episodes.csv", "env2", "pul", 0)
    want = _row(TABLE2, "env2", "pul", 0)
    for key in ("seed", "steps", "termination_reason", "collisions"):
        assert got[key] == want[key], key
    for key in ("time_s", "path_m", "completeness"):
        assert float(got[key]) == pytest.approx(float(want[key]), abs=1e-9), key

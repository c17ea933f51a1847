"""The evaluation tables: an 80-column terminal table, and Markdown / CSV / JSON on stdout."""

from __future__ import annotations

import csv
import io
import json

import pytest

from pulslam.cli import main
from pulslam.evaluate import EvalSpec, Summary, format_table
from pulslam.evaluation.report import format_table_text

WORLDS = ("env2", "env3", "env4", "tb3_house", "generated-rooms-17")
METHODS = ("frontier", "rrt", "dasl-env1", "pul")


def _summaries(trials: int = 10) -> list[Summary]:
    """Wide values on purpose: four-digit times with large spreads, collisions, n = 10."""
    out = []
    for w, world in enumerate(WORLDS):
        for m, method in enumerate(METHODS):
            out.append(Summary(world=world, method=method, n=trials,
                               time_mean=1000.0 - 37.5 * (w + m), time_std=412.25,
                               path_mean=152.34 - w, path_std=48.9, completeness_mean=99.87,
                               completeness_std=12.3, collisions=m % 2, finished=trials - m))
    return out


def test_text_table_for_5_worlds_by_4_methods_fits_80_columns() -> None:
    spec = EvalSpec(worlds=WORLDS, methods=METHODS, trials=10, seed=123456, max_time=1000.0)
    text = format_table_text(_summaries(), spec)
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= 80, text
    assert len(lines) == 2 + 5 * (1 + 4)  # title, header, a label line + 4 rows per world
    header = lines[1].split()
    assert header == ["method", "time", "s", "path", "m", "compl.", "%", "done", "coll."]
    assert "…" not in text  # nothing cut short
    # env2: the best time among collision-free methods (frontier, dasl-env1) is dasl-env1's
    # 1000 - 37.5 · 2 = 925; paths and completeness tie, the first listed method gets the *
    env2 = [line.split() for line in lines[2:7]]
    assert env2[0] == ["env2"]
    assert env2[1] == ["frontier", "1000", "±", "412", "152", "±", "48.9*", "99.9", "±",
                       "12.3*", "10/10", "0/10"]
    assert env2[3][:4] == ["dasl-env1", "925", "±", "412*"]
    assert env2[4][:4] == ["pul", "888", "±", "412"]  # 887.5 → 888; a collision: no *
    assert env2[4][-2:] == ["7/10", "1/10"]


def test_compact_numbers_by_hand() -> None:
    spec = EvalSpec(worlds=("env2",), methods=("frontier",), trials=1, seed=0, max_time=60.0)
    summary = Summary(world="env2", method="frontier", n=1, time_mean=59.96, time_std=0.0,
                      path_mean=7.3449, path_std=0.0, completeness_mean=100.0,
                      completeness_std=0.0, collisions=0, finished=1)
    row = format_table_text([summary], spec).splitlines()[3].split()
    assert row == ["frontier", "60.0", "±", "0.00*", "7.34", "±", "0.00*", "100.0", "±",
                   "0.0*", "1/1", "0/1"]


def test_machine_readable_formats_hold_the_same_numbers() -> None:
    spec = EvalSpec(worlds=WORLDS, methods=METHODS, trials=10, seed=0, max_time=1000.0)
    summaries = _summaries()
    items = json.loads(format_table(summaries, spec, "json"))
    rows = list(csv.DictReader(io.StringIO(format_table(summaries, spec, "csv"))))
    assert len(items) == len(rows) == 20
    assert items[0]["time_mean"] == pytest.approx(float(rows[0]["time_mean"])) == 1000.0
    assert items[0]["paper_time"] == pytest.approx(322.14)  # env2 frontier, published
    assert items[-1]["paper_time"] is None
    assert format_table(summaries, spec, "markdown").count("\n| ") == 20 + 1
    with pytest.raises(Exception, match="table_format"):
        format_table(summaries, spec, "xml")


def test_cli_prints_csv_on_stdout_and_progress_on_stderr(
        tmp_path: object, capsys: pytest.CaptureFixture[str]) -> None:
    out = f"{tmp_path}/eval"
    main(["evaluate", "--worlds", "env1", "--methods", "frontier,rrt", "--trials", "2",
          "--seed", "7", "--backend", "oracle", "--max-time", "3", "--jobs", "1",
          "--format", "csv", "--out", out])
    captured = capsys.readouterr()
    table = list(csv.DictReader(io.StringIO(captured.out)))
    assert [(r["world"], r["method"], r["n"]) for r in table] == [("env1", "frontier", "2"),
                                                                 ("env1", "rrt", "2")]
    assert float(table[0]["time_mean"]) == pytest.approx(3.0)  # 15 steps of 0.2 s, the cap
    assert "(seed 7)" in captured.err and "(seed 8)" in captured.err
    # the same folder again: nothing re-runs, the default text table comes out
    main(["evaluate", "--worlds", "env1", "--methods", "frontier,rrt", "--trials", "2",
          "--seed", "7", "--backend", "oracle", "--max-time", "3", "--jobs", "1",
          "--out", out])
    text = capsys.readouterr().out
    assert max(len(line) for line in text.splitlines()) <= 80
    assert "seeds 7..8" in text and "\nenv1\n" in text
    with pytest.raises(SystemExit) as exc:
        main(["evaluate", "--worlds", "env1", "--methods", "frontier", "--format", "xml",
              "--out", f"{tmp_path}/other"])
    assert exc.value.code == 2
    assert "--format 'xml'" in capsys.readouterr().err

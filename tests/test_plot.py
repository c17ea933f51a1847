"""``pulslam plot`` and the figures: a re-drawn figure plots the data of the original, the
completeness curve ends at the table's value, PDF and SVG files are valid, styles hold."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pulslam.cli import main
from pulslam.evaluate import EvalSpec, evaluate, read_episodes
from pulslam.plots import style
from pulslam.trace import read_trace

SPEC = EvalSpec(worlds=("env1",), methods=("frontier", "rrt"), trials=2, seed=5,
                backend="oracle", max_time=8.0)


class _Drawn:
    """Captures every figure the library saves: path name → figure."""

    def __init__(self, monkeypatch: pytest.MonkeyPatch) -> None:
        self.figures: dict[str, Any] = {}
        original = style.save_figure

        def save(fig: Any, path: Any, dpi: int = 150) -> Path:
            self.figures[Path(path).name] = fig
            return original(fig, path, dpi)

        monkeypatch.setattr(style, "save_figure", save)


def _lines(fig: Any) -> list[tuple[str, np.ndarray]]:
    return [(line.get_label(), np.asarray(line.get_xydata()))
            for ax in fig.axes for line in ax.get_lines()]


def _same_lines(a: Any, b: Any) -> None:
    la, lb = _lines(a), _lines(b)
    assert len(la) == len(lb) > 0
    for (name_a, xy_a), (name_b, xy_b) in zip(la, lb, strict=True):
        assert name_a == name_b
        np.testing.assert_array_equal(xy_a, xy_b)


@pytest.fixture(scope="module")
def evaluation(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("plot") / "eval"
    with pytest.MonkeyPatch.context() as mp:
        drawn = _Drawn(mp)
        evaluate(SPEC, out, jobs=1)
    return out, drawn.figures


def test_evaluate_draws_completeness_that_ends_at_the_table_value(
        evaluation: tuple[Path, dict[str, Any]]) -> None:
    out, figures = evaluation
    rows = read_episodes(out / "episodes.csv")
    fig = figures["completeness_vs_time_env1.png"]
    curves = {label: xy for label, xy in _lines(fig)}
    for method, label in (("frontier", "Frontier (n=2)"), ("rrt", "RRT (n=2)")):
        table = np.mean([r["completeness"] for r in rows if r["method"] == method])
        assert curves[label][-1, 1] == pytest.approx(100 * table, abs=1e-9)
        assert curves[label][-1, 0] == pytest.approx(8.0)
    for r in rows:  # every episode's trace ends at its row's numbers
        trace = read_trace(out / "episodes" / "env1" / r["method"] / f"trial_{r['trial']:03d}.npz")
        assert trace["completeness"][-1] == r["completeness"]
        assert trace["time"][-1] == pytest.approx(r["time_s"])
        csv_file = out / "episodes" / "env1" / r["method"] / f"trial_{r['trial']:03d}.csv"
        assert csv_file.read_text().count("\n") == len(trace) + 1


def test_pulslam_plot_redraws_the_same_data(evaluation: tuple[Path, dict[str, Any]],
                                            tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    out, original = evaluation
    drawn = _Drawn(monkeypatch)
    main(["plot", str(out), "--out", str(tmp_path)])
    names = {"completeness_vs_time_env1.png", "completeness_vs_path_env1.png",
             "dopt_vs_time_env1.png", "trajectories_env1.png"}
    assert names <= set(original) and set(drawn.figures) == names
    for name in names:
        _same_lines(original[name], drawn.figures[name])
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the trajectory panels are the traces' paths: true path first, then the estimate
    rows = read_episodes(out / "episodes.csv")
    trace = read_trace(out / "episodes" / "env1" / "frontier" / "trial_000.npz")
    first_panel = drawn.figures["trajectories_env1.png"].axes[0]
    trial = int(first_panel.get_title().rsplit(" ", 1)[-1].rstrip(")"))
    assert trial in {r["trial"] for r in rows if r["method"] == "frontier"}
    trace = read_trace(out / "episodes" / "env1" / "frontier" / f"trial_{trial:03d}.npz")
    np.testing.assert_array_equal(first_panel.get_lines()[0].get_xydata(),
                                  trace.final_map["true_path"][:, :2])


def test_methods_labels_and_shared_panels(evaluation: tuple[Path, dict[str, Any]],
                                          tmp_path: Path,
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    out, _ = evaluation
    drawn = _Drawn(monkeypatch)
    main(["plot", str(out), "--out", str(tmp_path), "--methods", "rrt,frontier",
          "--labels", "rrt=Random tree,frontier=Frontier (ours)", "--figure",
          "completeness-path", "--figure", "trajectories", "--dpi", "60"])
    fig = drawn.figures["completeness_vs_path_env1.png"]
    assert [label for label, _ in _lines(fig)] == ["Random tree (n=2)", "Frontier (ours) (n=2)"]
    colours = [line.get_color() for line in fig.axes[0].get_lines()]
    assert colours == [style.METHOD_COLOURS["rrt"], style.METHOD_COLOURS["frontier"]]
    panels = drawn.figures["trajectories_env1.png"].axes
    assert [ax.get_title().split(" (trial")[0] for ax in panels] == ["Random tree",
                                                                       "Frontier (ours)"]
    assert panels[0].get_xlim() == panels[1].get_xlim()
    assert panels[0].get_ylim() == panels[1].get_ylim()
    # the legend (with the map key) lies outside every panel
    legend = drawn.figures["trajectories_env1.png"].legends[0]
    texts = [t.get_text() for t in legend.get_texts()]
    assert texts[:3] == ["free", "unknown", "occupied"]
    renderer = drawn.figures["trajectories_env1.png"].canvas.get_renderer()
    box = legend.get_window_extent(renderer)
    assert all(not box.overlaps(ax.get_window_extent(renderer)) for ax in panels)


def test_pdf_and_svg_are_valid_files(evaluation: tuple[Path, dict[str, Any]],
                                     tmp_path: Path) -> None:
    out, _ = evaluation
    two = ["--figure", "trajectories", "--figure", "dopt-time"]  # a map image and a log axis
    main(["plot", str(out), "--out", str(tmp_path / "pdf"), "--format", "pdf", *two])
    main(["plot", str(out), "--out", str(tmp_path / "svg"), "--format", "svg", *two])
    pdfs = sorted((tmp_path / "pdf").glob("*.pdf"))
    svgs = sorted((tmp_path / "svg").glob("*.svg"))
    assert len(pdfs) == len(svgs) == 2
    for pdf in pdfs:
        data = pdf.read_bytes()
        assert data.startswith(b"%PDF-") and data.rstrip().endswith(b"%%EOF")
        assert b"/Type /Page" in data
    for svg in svgs:
        root = ET.parse(svg).getroot()
        assert root.tag == "{http://www.w3.org/2000/svg}svg"
        assert float(root.get("width", "0pt").rstrip("pt")) > 100
    # the same data gives the same bytes (no time stamps in vector files)
    main(["plot", str(out), "--out", str(tmp_path / "svg2"), "--format", "svg", *two])
    for svg in svgs:
        assert (tmp_path / "svg2" / svg.name).read_bytes() == svg.read_bytes()


def test_explore_folder_map_redraws_from_its_trace(tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    drawn = _Drawn(monkeypatch)
    ex = tmp_path / "ex"
    main(["explore", "--world", "env1", "--backend", "oracle", "--max-time", "6",
          "--out", str(ex), "--figure-format", "svg"])
    assert {p.name for p in ex.iterdir()} >= {"metrics.json", "trace.npz", "trace.csv",
                                               "map.svg"}
    first = drawn.figures.pop("map.svg")
    main(["plot", str(ex), "--out", str(tmp_path / "again"), "--figure", "map"])
    _same_lines(first, drawn.figures["map.png"])
    trace = read_trace(ex / "trace.npz")
    metrics = json.loads((ex / "metrics.json").read_text())
    assert len(trace) == metrics["steps"] + 1
    assert trace["completeness"][-1] == metrics["completeness"]
    np.testing.assert_array_equal(first.axes[0].get_lines()[0].get_xydata()[:, 0],
                                  trace["x_true"])
    assert first.axes[0].get_title().startswith("frontier on env1 (seed 0): ")


def test_training_folder_curves(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from pulslam.plots.training import moving_average
    from pulslam.training.episodes import COLUMNS, EpisodeRow

    run = tmp_path / "run"
    run.mkdir()
    rows = [EpisodeRow("full", 0, k + 1, 0, 100 * (k + 1), 100, 20.0, 3.0, 0.1 * (k % 7),
                       float(k % 5), "map_stagnation") for k in range(30)]
    (run / "episodes.csv").write_text(",".join(COLUMNS) + "\n" + "".join(
        ",".join(r.as_strings()) + "\n" for r in rows))
    drawn = _Drawn(monkeypatch)
    main(["plot", str(run), "--format", "pdf"])
    fig = drawn.figures["training.pdf"]
    reward_panel = fig.axes[0].get_lines()
    np.testing.assert_array_equal(reward_panel[0].get_ydata(), [r.reward for r in rows])
    np.testing.assert_allclose(reward_panel[1].get_ydata(),
                               moving_average(np.array([r.reward for r in rows]), 3))
    assert (run / "training.pdf").read_bytes().startswith(b"%PDF-")


@pytest.mark.parametrize(("args", "message"), [
    (["--format", "jpg"], "--format 'jpg': use one of png, pdf, svg"),
    (["--dpi", "5"], "--dpi 5: use an integer from 20 to 2400"),
    (["--labels", "pul"], "--labels: 'pul' is not method=label"),
    (["--methods", "oracle"], "--methods: 'oracle' has no episodes in this folder"),
    (["--figure", "map"], "--figure 'map': this folder has the figures completeness-time"),
])
def test_bad_arguments_are_one_line_errors(evaluation: tuple[Path, dict[str, Any]],
                                           capsys: pytest.CaptureFixture[str],
                                           args: list[str], message: str) -> None:
    out, _ = evaluation
    with pytest.raises(SystemExit) as exc:
        main(["plot", str(out), *args])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("pulslam: error: ") and message in err and err.count("\n") == 1


def test_not_a_results_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["plot", str(tmp_path)])
    assert "not a results folder pulslam plot can read" in capsys.readouterr().err


def test_method_colours_are_distinct_and_stable() -> None:
    names = ["pul", "frontier", "rrt", "dasl", "oracle", "mine", "yours"]
    colours = style.method_colours(names)
    assert len(set(colours.values())) == len(names)
    assert colours["pul"] == style.OKABE_ITO["vermillion"]
    assert style.method_colours(["mine", "pul"])["pul"] == colours["pul"]
    assert set(colours.values()) <= set(style.OKABE_ITO.values())


def test_evaluate_figure_format_adds_vector_figures(
        evaluation: tuple[Path, dict[str, Any]], monkeypatch: pytest.MonkeyPatch) -> None:
    out, original = evaluation
    drawn = _Drawn(monkeypatch)
    # the same arguments as the fixture's run: every episode is reused, only figures drawn
    main(["evaluate", "--out", str(out), "--worlds", "env1", "--methods", "frontier,rrt",
          "--trials", "2", "--seed", "5", "--backend", "oracle", "--max-time", "8",
          "--jobs", "1", "--figure-format", "svg"])
    for name in ("completeness_vs_time_env1", "trajectories_env1"):
        assert ET.parse(out / f"{name}.svg").getroot().tag.endswith("svg")
        _same_lines(original[f"{name}.png"], drawn.figures[f"{name}.svg"])

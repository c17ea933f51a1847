"""Episode traces: every column is the run's own number, files round-trip, and a policy
episode has the same trace through the gymnasium wrapper and through the episode loop."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from pulslam.config import load_config
from pulslam.errors import DataFormatError
from pulslam.evaluate import make_method_explorer
from pulslam.explore.runner import run_episode
from pulslam.reward import reward_from_config
from pulslam.run import ExplorationRun
from pulslam.trace import (
    COLUMN_NAMES,
    COLUMNS,
    MAP_KEYS,
    CompletenessMeter,
    TraceRecorder,
    read_trace,
)


class _Logging:
    """Wraps an explorer and logs each command it returns."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.commands: list[tuple[float, float]] = []

    def reset(self, run: Any) -> None:
        self.inner.reset(run)

    def command(self, run: Any) -> Any:
        cmd = self.inner.command(run)
        if cmd is not None:
            self.commands.append((float(cmd[0]), float(cmd[1])))
        return cmd


@pytest.fixture(scope="module")
def frontier_episode() -> tuple[Any, Any, _Logging]:
    cfg = load_config()
    run = ExplorationRun("env1", "gtsam", cfg, seed=2)
    run.reset(seed=2)
    explorer = _Logging(make_method_explorer("frontier", cfg, seed=2))
    result = run_episode(run, explorer, max_time=12.0, trace=True,
                         trace_meta={"world": "env1", "method": "frontier", "seed": 2})
    return run, result, explorer


def test_completeness_meter_equals_the_run_measure_step_by_step() -> None:
    for mode in ("observed", "free"):
        cfg = load_config(overrides=(f"metrics.completeness={mode}",))
        run = ExplorationRun("env1", "gtsam", cfg, seed=0)
        run.reset(seed=0)
        meter = CompletenessMeter(run)
        explorer = make_method_explorer("frontier", cfg, seed=0)
        explorer.reset(run)
        values = []
        for _ in range(25):
            assert meter(run.grid) == run.completeness()  # the same integers, the same float
            values.append(meter(run.grid))
            run.step(*explorer.command(run))
        assert values[-1] > values[0] > 0.0


def test_rows_are_the_runs_state_and_the_command_chosen_in_it(
        frontier_episode: tuple[Any, Any, _Logging]) -> None:
    run, result, explorer = frontier_episode
    trace = result.trace
    n = run.steps + 1
    assert len(trace) == n == 61  # 12 s at 0.2 s, plus the reset row
    np.testing.assert_array_equal(trace["step"], np.arange(n))
    np.testing.assert_allclose(trace["time"], 0.2 * np.arange(n), atol=1e-9)
    truth = run.true_path
    np.testing.assert_array_equal(np.column_stack(
        (trace["x_true"], trace["y_true"], trace["theta_true"])), truth)
    np.testing.assert_array_equal(np.column_stack(
        (trace["x_est"], trace["y_est"], trace["theta_est"])), run.estimated_path)
    # the command chosen in row k moved the robot to row k + 1; none on the last row
    cmds = np.array(explorer.commands)
    np.testing.assert_array_equal(trace["v"][:-1], cmds[:, 0])
    np.testing.assert_array_equal(trace["omega"][:-1], cmds[:, 1])
    assert math.isnan(trace["v"][-1]) and math.isnan(trace["omega"][-1])
    assert set(trace["action"]) == {-1.0}  # frontier has no discrete actions
    steps = np.hypot(np.diff(truth[:, 0]), np.diff(truth[:, 1]))
    np.testing.assert_allclose(trace["path_length"], np.concatenate(([0.0], np.cumsum(steps))))
    m = result.metrics
    assert trace["completeness"][-1] == m.completeness
    assert trace["path_length"][-1] == pytest.approx(m.path_m, abs=1e-12)
    assert trace["coverage"][-1] == m.coverage
    assert list(trace["termination"]) == [""] * (n - 1) + ["timeout"]
    assert trace.meta["termination_reason"] == "timeout"
    assert trace.meta["method"] == "frontier" and trace.meta["seed"] == 2
    # known area and c_t agree: c_t = min(known / free area, 1)
    free = trace.meta["world_free_area"]
    np.testing.assert_allclose(trace["coverage"], np.minimum(trace["known_area"] / free, 1.0))
    np.testing.assert_allclose(np.diff(trace["known_area"]), trace["delta_area"][1:], atol=1e-9)


def test_covariance_and_d_opt_columns(frontier_episode: tuple[Any, Any, _Logging]) -> None:
    run, result, _ = frontier_episode
    trace = result.trace
    last = run.last.estimate.covariance
    cols = ("cov_xx", "cov_xy", "cov_xtheta", "cov_yy", "cov_ytheta", "cov_thetatheta")
    want = (last[0, 0], last[0, 1], last[0, 2], last[1, 1], last[1, 2], last[2, 2])
    assert tuple(trace[c][-1] for c in cols) == tuple(float(w) for w in want)
    assert trace["d_opt"][-1] == run.last.d_opt
    assert np.all(trace["d_opt"] > 0)


def test_reward_columns_without_an_agent_are_what_pur_pays(
        frontier_episode: tuple[Any, Any, _Logging]) -> None:
    _, result, _ = frontier_episode
    t = result.trace
    cfg = load_config()
    assert math.isnan(t["reward"][0]) and t["reward_branch"][0] == ""
    for k in (1, 17, len(t) - 1):
        terms = reward_from_config("pur", t["delta_area"][k], t["distance"][k], t["d_opt"][k],
                                   False, cfg.reward)
        assert t["reward"][k] == terms.total and t["reward_branch"][k] == terms.branch
        # eq. 1's progress branch by hand: 1 + tanh(η / f(Σ)) − P_t
        if terms.branch == "progress":
            eta = cfg.reward.eta * cfg.reward.uncertainty_scale
            assert t["reward_uncertainty"][k] == pytest.approx(math.tanh(eta / t["d_opt"][k]))
            assert t["reward"][k] == pytest.approx(
                1.0 + t["reward_uncertainty"][k] - t["path_penalty"][k])
    assert np.all(np.isnan(t["lsd_counter"]))


def test_files_round_trip(frontier_episode: tuple[Any, Any, _Logging], tmp_path: Path) -> None:
    trace = frontier_episode[1].trace
    npz, csv_path = trace.save(tmp_path / "trace")
    assert (npz.name, csv_path.name) == ("trace.npz", "trace.csv")
    back = read_trace(npz)
    for name in COLUMN_NAMES:
        np.testing.assert_array_equal(back[name], trace[name])
    assert back.meta == trace.meta
    assert set(back.final_map) == set(MAP_KEYS)
    with csv_path.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert tuple(rows[0]) == COLUMN_NAMES and len(rows) == len(trace)
    for name in ("time", "x_est", "cov_xy", "completeness", "reward"):
        parsed = np.array([float(r[name]) if r[name] else math.nan for r in rows])
        np.testing.assert_array_equal(parsed, trace[name])  # floats round-trip, NaN = empty
    assert rows[-1]["termination"] == "timeout" and rows[-1]["v"] == ""
    assert len({name for name, _, _ in COLUMNS}) == len(COLUMNS)


def test_bad_trace_files_are_named(tmp_path: Path) -> None:
    with pytest.raises(DataFormatError, match="no such trace file"):
        read_trace(tmp_path / "missing.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(DataFormatError, match=r"junk\.npz: not a readable trace"):
        read_trace(junk)
    other = tmp_path / "other.npz"
    buffer = io.BytesIO()
    np.savez(buffer, time=np.zeros(3))
    other.write_bytes(buffer.getvalue())
    with pytest.raises(DataFormatError, match=r"other\.npz: not a pulslam trace \(lacks step"):
        read_trace(other)


def test_policy_episode_has_one_trace_through_the_env_and_the_loop(tmp_path: Path) -> None:
    from pulslam.env import ExplorationEnv
    from pulslam.explore.policy import PolicyExplorer, load_policy

    loaded = load_policy("pul")
    cfg = loaded.config.model_copy(deep=True)
    cfg.env.start = "world"
    env = TraceRecorder(ExplorationEnv("env2", backend="gtsam", config=cfg, seed=0),
                        folder=tmp_path)
    obs, _ = env.reset(seed=0)
    rewards, terminated = [], False
    while env.unwrapped.run.time < 20.0 - 1e-9 and not terminated:
        obs, reward, terminated, _, _ = env.step(loaded.act(obs))
        rewards.append(reward)
    a = env.current.trace() if env.current is not None else read_trace(
        tmp_path / "episode_0000.npz")
    run = ExplorationRun("env2", "gtsam", load_config(), seed=0)
    run.reset(seed=0)
    explorer = PolicyExplorer(loaded)
    b = run_episode(run, explorer, max_time=20.0, trace=True).trace
    assert len(a) == len(b) > 1
    np.testing.assert_array_equal(a["reward"][1:], np.array(rewards))
    np.testing.assert_array_equal(b["action"][:-1], np.array(explorer.actions, dtype=float))
    for name in COLUMN_NAMES:
        if name == "termination":
            continue
        x, y = a[name][:-1], b[name][:-1]  # the loop's last row: the agent never saw it
        if x.dtype.kind == "f":
            np.testing.assert_array_equal(x, y, err_msg=name)
        else:
            assert list(x) == list(y), name
    assert not np.isnan(b["lsd_counter"][:-1]).any()

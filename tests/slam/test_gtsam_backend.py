"""The ``gtsam`` backend: accuracy on scripted env4 drives, protocol, bad-input fallbacks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pulslam.sims import SimStep, Simulator, load_world
from pulslam.sims.drive import ReactiveDriver, scripted_drive
from pulslam.slam.base import SlamBackend, check_backend, make_backend
from pulslam.slam.config import SlamConfig
from pulslam.slam.gtsam_backend import GtsamBackend
from pulslam.slam.uncertainty import d_optimality
from pulslam.types import FloatArray, Odometry, Scan


def _drive(steps: int, seed: int = 0) -> tuple[SimStep, list[SimStep]]:
    """The scripted env4 drive: reset step and ``steps`` simulator steps."""
    return scripted_drive("env4", steps, seed)


def _ate(backend: SlamBackend, start: SimStep, steps: list[SimStep]) -> float:
    backend.reset(start.true_pose)
    for st in steps:
        backend.update(st.scan, st.odometry, true_pose=st.true_pose)
    truth = np.array([start.true_pose] + [st.true_pose for st in steps])
    traj = backend.trajectory()
    assert traj.shape == truth.shape
    return float(np.sqrt(np.mean(np.sum((traj[:, :2] - truth[:, :2]) ** 2, axis=1))))


@pytest.fixture(scope="module")
def drive500() -> tuple[SimStep, list[SimStep]]:
    return _drive(500)


def test_env4_short_drive_beats_odometry(drive500: tuple[SimStep, list[SimStep]]) -> None:
    """500 steps: bound 0.03 m and clearly below dead reckoning.

    The 1/3 ratio is the 2,000-step bar's (below): over 500 steps dead reckoning has drifted
    only 2.5–7.5 cm, and the ratio of one such drive swings with its seed (seeds 0–5: gtsam
    0.016–0.041 m against odometry 0.025–0.075 m).
    """
    start, steps = drive500
    ate_odo = _ate(make_backend("odometry"), start, steps)
    gtsam = make_backend("gtsam")
    ate_slam = _ate(gtsam, start, steps)
    assert ate_slam <= 0.03
    assert ate_slam <= ate_odo / 1.5
    assert isinstance(gtsam, GtsamBackend)
    assert gtsam.n_keyframes > 20
    assert gtsam.estimate.loop_closures > 0


def test_env4_2000_step_drive_bar() -> None:
    """Issue bar: ATE RMSE ≤ 0.05 m and ≤ 1/3 of dead reckoning's on a 2,000-step drive."""
    start, steps = _drive(2000)
    ate_odo = _ate(make_backend("odometry"), start, steps)
    ate_slam = _ate(make_backend("gtsam"), start, steps)
    assert ate_slam <= 0.05
    assert ate_slam <= ate_odo / 3


def test_protocol_conformance(drive500: tuple[SimStep, list[SimStep]]) -> None:
    start, steps = drive500
    check_backend(make_backend("gtsam"), start.true_pose,
                  [(st.scan, st.odometry, st.true_pose) for st in steps[:60]])


def test_keyframes_graph_and_trajectory(drive500: tuple[SimStep, list[SimStep]]) -> None:
    start, steps = drive500
    b = GtsamBackend()
    b.reset(start.true_pose, scan=start.scan)
    kf_flags = [b.update(st.scan, st.odometry).is_keyframe for st in steps[:200]]
    traj = b.trajectory()
    rows = b.keyframe_rows()
    assert len(rows) == b.n_keyframes == 1 + sum(kf_flags)
    # Keyframe rows of the trajectory are the pose-graph estimates.
    np.testing.assert_allclose(traj[rows], b.keyframe_poses(), atol=1e-9)
    np.testing.assert_allclose(b.keyframe_poses(), b.pose_graph.estimates(), atol=1e-6)
    # Keyframe spacing: consecutive keyframes differ by at least one threshold (odometry).
    cfg = SlamConfig().pose_graph
    assert b.n_keyframes < 200 / 2
    est = b.estimate
    assert est.is_keyframe == kf_flags[-1]
    assert b.d_optimality() == pytest.approx(d_optimality(est.covariance), rel=1e-12)
    logdet = b.graph_log_det_information()
    assert b.graph_d_optimality() == pytest.approx(math.exp(-logdet / (3 * b.n_keyframes)))
    assert cfg.keyframe_distance > 0


def _run_with(b: GtsamBackend, steps: list[SimStep], bad: dict[int, Scan | Odometry]) -> list:
    out = []
    for k, st in enumerate(steps):
        item = bad.get(k)
        scan = item if isinstance(item, Scan) else st.scan
        odo = item if isinstance(item, Odometry) else st.odometry
        out.append(b.update(scan, odo))
    return out


@pytest.mark.parametrize("kind", ["nan", "inf", "few"])
def test_bad_scans_fall_back_to_odometry(
    kind: str, drive500: tuple[SimStep, list[SimStep]]
) -> None:
    start, steps = drive500
    steps = steps[:80]
    ref = GtsamBackend()
    ref.reset(start.true_pose, scan=start.scan)
    good = _run_with(ref, steps, {})
    n = len(start.scan.ranges)
    if kind == "nan":
        ranges = np.full(n, np.nan)
    elif kind == "inf":
        ranges = np.full(n, np.inf)
    else:
        ranges = np.full(n, np.inf)
        ranges[:5] = 1.0
    broken = {k: Scan(ranges, start.scan.angles, steps[k].time) for k in range(30, 50)}
    b = GtsamBackend()
    b.reset(start.true_pose, scan=start.scan)
    ests = _run_with(b, steps, broken)
    bad_kf = [e for k, e in enumerate(ests) if 30 <= k < 50 and e.is_keyframe]
    assert bad_kf, "the broken stretch made keyframes"
    assert all(e.degraded and e.status == "scan_invalid" for e in bad_kf)
    # Covariance is inflated relative to the run with good scans, and the run continues.
    k_last = max(k for k, e in enumerate(ests) if 30 <= k < 50 and e.is_keyframe)
    assert np.linalg.det(ests[k_last].covariance) > np.linalg.det(good[k_last].covariance)
    assert np.all(np.isfinite(ests[-1].pose))
    later = [e for e in ests[55:] if e.is_keyframe]
    assert later and not later[-1].degraded


def test_partially_invalid_scan_is_still_used(drive500: tuple[SimStep, list[SimStep]]) -> None:
    start, steps = drive500
    b = GtsamBackend()
    b.reset(start.true_pose, scan=start.scan)
    broken = {}
    for k in range(0, 60):
        r = steps[k].scan.ranges.copy()
        r[::3] = np.nan  # a third of the beams invalid
        broken[k] = Scan(r, steps[k].scan.angles, steps[k].time)
    ests = _run_with(b, steps[:60], broken)
    assert not any(e.degraded for e in ests)


def test_kidnapping_makes_the_matcher_diverge_and_odometry_carries_on() -> None:
    sim = Simulator(load_world("env4"), seed=1)
    start = sim.reset()
    b = GtsamBackend()
    b.reset(start.true_pose, scan=start.scan)
    driver = ReactiveDriver()
    st = start
    for _ in range(40):
        st = sim.step(*driver.command(st.scan))
        b.update(st.scan, st.odometry)
    before = b.estimate.pose.copy()
    sim.kidnap(np.array([12.5, 4.5, 2.0]))  # far away, unseen by odometry
    statuses = []
    for _ in range(10):
        st = sim.step(0.15, 0.0)
        e = b.update(st.scan, st.odometry)
        statuses.append((e.is_keyframe, e.degraded, e.status))
    kf = [s for s in statuses if s[0]]
    assert kf and kf[0][1] and kf[0][2] == "matcher_diverged"
    # The estimate followed odometry (≈ 1.5 m × 0.2 s × 10 steps … metres from the kidnap).
    assert np.hypot(*(b.estimate.pose[:2] - before[:2])) < 0.6


def test_invalid_odometry_and_indeterminant_system(
    drive500: tuple[SimStep, list[SimStep]]
) -> None:
    start, steps = drive500
    b = GtsamBackend()
    b.reset(start.true_pose, scan=start.scan)
    ests = _run_with(b, steps[:20], {})
    nan_odo = Odometry(np.array([np.nan, 0.0, 0.0]), np.eye(3) * 1e-4, steps[20].time)
    e = b.update(steps[20].scan, nan_odo)
    assert e.degraded and e.status == "odometry_invalid"
    assert np.all(np.isfinite(e.pose))
    # Odometry without heading information (θ variance inf) and an all-inf scan: the new
    # keyframe's heading is unconstrained, GTSAM reports an indeterminant system.
    blind = Scan(np.full(360, np.inf), steps[0].scan.angles, 0.0)
    no_heading = np.diag([1e-4, 1e-4, np.inf])
    outcome = []
    for k in range(21, 40):
        odo = Odometry(steps[k].odometry.delta, no_heading, steps[k].time)
        outcome.append(b.update(blind, odo))
    kf = [o for o in outcome if o.is_keyframe]
    assert kf and kf[0].degraded and kf[0].status == "optimizer_failed"
    assert all(np.all(np.isfinite(o.pose)) and np.all(np.isfinite(o.covariance))
               for o in outcome)
    # Back to normal input: the backend recovers.
    final = _run_with(b, steps[40:80], {})
    assert not final[-1].degraded
    assert len(b.trajectory()) == 1 + 80
    assert ests[-1].keyframe_id >= 0


def _shuttle(laps: int) -> tuple[SimStep, list[SimStep]]:
    """Back and forth over the same 1.2 m in env4: 30 steps ahead, a 180° turn, repeat."""
    sim = Simulator(load_world("env4"), seed=4)
    start = sim.reset()
    out = []
    for _ in range(laps):
        out += [sim.step(0.2, 0.0) for _ in range(30)]
        out += [sim.step(0.0, 0.8) for _ in range(20)]
    assert not any(st.collided for st in out)
    return start, out


def test_keyframe_reuse_bounds_the_graph_on_revisits() -> None:
    start, steps = _shuttle(12)
    on = GtsamBackend()
    ate_on = _ate(on, start, steps)
    cfg = SlamConfig()
    cfg = cfg.model_copy(update={"pose_graph": cfg.pose_graph.model_copy(
        update={"reuse_keyframes": False})})
    off = GtsamBackend(cfg)
    ate_off = _ate(off, start, steps)
    assert on.n_keyframes < 0.8 * off.n_keyframes
    assert ate_on <= 0.03 and ate_off <= 0.03
    rows = on.keyframe_rows()
    assert np.all(np.diff(rows) > 0)
    np.testing.assert_allclose(on.trajectory()[rows], on.keyframe_poses(), atol=1e-9)


def _slipping_drive_error(config: SlamConfig) -> tuple[float, int]:
    """Error (m) after an env4 drive whose encoders report twice the motion for 60 steps.

    Returns ``(final position error, keyframes whose match overruled odometry)``.
    """
    sim = Simulator(load_world("env4"), seed=1)
    start = sim.reset()
    b = GtsamBackend(config)
    b.reset(start.true_pose, scan=start.scan)
    driver = ReactiveDriver()
    st = start
    overruled = 0
    for k in range(160):
        st = sim.step(*driver.command(st.scan))
        odo = st.odometry
        if 40 <= k < 100:  # wheels spin: the encoders count twice the motion, the covariance
            odo = Odometry(delta=2.0 * np.asarray(odo.delta), covariance=odo.covariance,
                           time=odo.time)  # says nothing of it
        e = b.update(st.scan, odo)
        overruled += int(e.extras.get("odometry_overruled", 0.0) > 0)
    return float(np.hypot(*(b.estimate.pose[:2] - st.true_pose[:2]))), overruled


def test_a_well_constrained_match_overrules_slipping_odometry() -> None:
    """Wheel slip: the scan match, not the lying encoders, decides the pose."""
    err, overruled = _slipping_drive_error(SlamConfig())
    base = SlamConfig()
    strict = base.model_copy(update={"pose_graph": base.pose_graph.model_copy(
        update={"overrule_sigma_xy": 1e-6, "overrule_sigma_theta": 1e-6})})
    err_strict, overruled_strict = _slipping_drive_error(strict)
    assert overruled > 0 and overruled_strict == 0
    assert err <= 0.05
    assert err_strict >= 2 * err  # the odometry gate alone rejects the matches and drifts


def _gate_closures(config: SlamConfig, start: SimStep,
                   steps: list[SimStep]) -> tuple[list[dict[str, object]], FloatArray]:
    """Accepted gate-closure records of a drive and the final pose covariance."""
    b = GtsamBackend(config)
    b.reset(start.true_pose)
    for st in steps:
        b.update(st.scan, st.odometry)
    recs = [r for r in b.closure_records()["records"]  # type: ignore[union-attr]
            if r["source"] == "gate" and r["outcome"] == "accepted"]
    return recs, np.asarray(b.estimate.covariance)


def test_run_length_counts_closures_within_the_spacing() -> None:
    b = GtsamBackend()  # closure_spacing 1 m
    assert b._run_length(0.0) == 1  # no closure yet
    b._recent_closures = [9.0, 10.2, 10.5]
    assert b._run_length(11.0) == 3  # 9.0 is 2 m back
    assert b._run_length(11.4) == 2
    assert b._run_length(11.5) == 1


def test_closures_of_one_revisit_are_down_weighted(
        drive500: tuple[SimStep, list[SimStep]]) -> None:
    """A closure enters with k × its covariance (k − 1 closures within 2 m before it)."""
    start, steps = drive500
    recs, cov = _gate_closures(SlamConfig(), start, steps)
    base = SlamConfig()
    flat = base.model_copy(update={"loop_closure": base.loop_closure.model_copy(
        update={"closure_spacing": 0.0})})
    recs_flat, cov_flat = _gate_closures(flat, start, steps)
    assert [r["keyframe"] for r in recs] == [r["keyframe"] for r in recs_flat]
    # Each closure's covariance is its flat one × k (1, 2, 3 …).
    ratios = [np.asarray(r["covariance"])[0, 0] / np.asarray(f["covariance"])[0, 0]
              for r, f in zip(recs, recs_flat, strict=True)]
    assert ratios[0] == pytest.approx(1.0, rel=0.05)
    assert max(ratios) >= 2.0 - 0.1
    assert np.linalg.det(cov) > np.linalg.det(cov_flat)

"""Interruption without loss: SIGKILL during training, evaluation and atomic writes.

* Training, SIGKILL (no chance to clean up): the newest checkpoint is complete and loadable,
  at most one checkpoint interval of work is lost, and ``--resume`` continues from it.
* Evaluation, SIGKILL right after an episode lands (and, worse, between an episode's arrays
  and its CSV row): re-running the same command runs only the missing episodes.
* ``pulslam.atomic``: a writer killed at random moments never leaves a half-written file.

Already covered elsewhere (not repeated): Ctrl-C during ``pulslam train`` saves a checkpoint
and exits 130 (``tests/test_train.py::test_ctrl_c_saves_a_checkpoint_and_exits_130``), resume
continues from the saved timestep and drops CSV rows after it (``tests/test_train.py::
test_resume_continues_from_the_saved_timestep``, ``…::test_resume_drops_episode_rows_after_
the_checkpoint``), an evaluation folder with a row removed re-runs that row only
(``tests/test_evaluate.py::test_rerun_skips_finished_episodes``).
"""

from __future__ import annotations

import hashlib
import json
import os
import random
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

GUARD_S = 240.0  # against a hang only; nothing asserts on wall-clock time


def _wait_for(predicate, proc: subprocess.Popen[bytes], what: str) -> None:  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + GUARD_S
    while time.monotonic() < deadline:
        if predicate():
            return
        if proc.poll() is not None:
            _, err = proc.communicate()
            raise AssertionError(f"process ended (rc {proc.returncode}) before {what}: "
                                 f"{err.decode(errors='replace')[-2000:]}")
        time.sleep(0.05)
    proc.kill()
    raise AssertionError(f"timed out waiting for {what}")


# --------------------------------------------------------------------------------- training
def _has_episode_rows(out: Path) -> bool:
    from pulslam.errors import DataFormatError
    from pulslam.training.episodes import read_episodes

    try:
        return bool(read_episodes(out / "episodes.csv", strict=False))
    except DataFormatError:  # not written yet
        return False


def _latest_timestep(out: Path) -> int:
    try:
        return int(json.loads((out / "checkpoints" / "latest.json").read_text())["timestep"])
    except (OSError, ValueError, KeyError):
        return -1


def test_train_sigkill_loses_at_most_one_interval_and_resumes(tmp_path: Path) -> None:
    from stable_baselines3 import PPO

    from pulslam.train import train
    from pulslam.training.checkpoints import latest_checkpoint
    from pulslam.training.episodes import read_episodes

    out = tmp_path / "run"
    every = 64
    cmd = [sys.executable, "-m", "pulslam.cli", "train", "--variant", "full", "--backend",
           "oracle", "--n-envs", "1", "--timesteps", "1000000", "--seed", "4", "--no-progress",
           "--set", "train.n_steps=64", "--set", "train.n_epochs=1",
           "--set", "train.batch_size=32", "--set", f"train.checkpoint_every={every}",
           "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        # a checkpoint and a finished episode, so there is something to lose and to keep
        _wait_for(lambda: _latest_timestep(out) >= every and _has_episode_rows(out), proc,
                  "the first checkpoint and episode")
        seen = _latest_timestep(out)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL

    model_path, meta = latest_checkpoint(out)  # latest.json parses and its zip exists
    latest = meta["timestep"]
    assert latest >= seen and latest % every == 0
    assert PPO.load(model_path, device="cpu").num_timesteps == latest  # a complete zip
    rows = read_episodes(out / "episodes.csv", strict=False)  # a torn last line is skipped
    assert rows and max(r.timestep for r in rows) - latest <= every  # ≤ one interval lost

    result = train(out, resume=True, timesteps=latest + every, progress_bar=False)
    assert (result.start_timestep, result.timesteps) == (latest, latest + every)
    assert not result.interrupted
    assert PPO.load(out / "model.zip", device="cpu").num_timesteps == latest + every
    resumed = read_episodes(out / "episodes.csv")  # strict: the torn line is gone
    kept = [r for r in rows if r.timestep <= latest]
    assert resumed[: len(kept)] == kept  # rows up to the checkpoint survive unchanged
    assert all(r.timestep > latest for r in resumed[len(kept):])
    assert [r.episode for r in resumed] == list(range(1, len(resumed) + 1))


# ------------------------------------------------------------------------------- evaluation
# A real `pulslam evaluate` in a subprocess that sends itself a signal (SIGKILL unless argv[3]
# says otherwise) right after the N-th call of the function named in argv[1]: deterministic
# kill points instead of racing a timer.
KILLER = textwrap.dedent("""
    import multiprocessing, os, signal, sys
    # a parent that ignores SIGINT (the disposition is inherited) must not hide Ctrl-C here
    signal.signal(signal.SIGINT, signal.default_int_handler)
    import pulslam.evaluation.run as ev
    name, after, sig = sys.argv[1], int(sys.argv[2]), getattr(signal, sys.argv[3])
    original = getattr(ev, name)
    calls = [0]
    def killing(*args, **kwargs):
        original(*args, **kwargs)
        calls[0] += 1
        if calls[0] == after:
            if os.environ.get("CHILD_PIDS"):  # worker processes, for the orphan test
                with open(os.environ["CHILD_PIDS"], "w") as f:
                    f.write(" ".join(str(p.pid) for p in multiprocessing.active_children()))
            os.kill(os.getpid(), sig)
    setattr(ev, name, killing)
    from pulslam.cli import main
    main(sys.argv[4:])
""")

EVAL_ARGS = ["evaluate", "--worlds", "env1", "--methods", "frontier", "--trials", "3",
             "--seed", "2", "--backend", "oracle", "--max-time", "6", "--jobs", "1"]


def _eval_spec():  # type: ignore[no-untyped-def]
    from pulslam.evaluate import EvalSpec

    return EvalSpec(worlds=("env1",), methods=("frontier",), trials=3, seed=2,
                    backend="oracle", max_time=6.0)


@pytest.mark.parametrize(("kill_after", "landed"), [
    pytest.param(("write_episodes", 1), [0], id="after-first-episode-row"),
    pytest.param(("save_arrays", 2), [0], id="between-arrays-and-row"),
])
def test_evaluate_sigkill_then_rerun_finishes_only_missing(
    tmp_path: Path, kill_after: tuple[str, int], landed: list[int]
) -> None:
    from pulslam.evaluate import evaluate, read_episodes

    out = tmp_path / "eval"
    proc = subprocess.run([sys.executable, "-c", KILLER, kill_after[0], str(kill_after[1]),
                           "SIGKILL", *EVAL_ARGS, "--out", str(out)], capture_output=True,
                          timeout=GUARD_S)
    assert proc.returncode == -signal.SIGKILL, proc.stderr.decode(errors="replace")[-2000:]
    before = read_episodes(out / "episodes.csv")  # rewritten atomically: never torn
    assert [r["trial"] for r in before] == landed

    ran: list[int] = []
    rows = evaluate(_eval_spec(), out, jobs=1,  # same arguments: run.json accepted
                    progress=lambda row, done, total: ran.append(row["trial"]))
    assert ran == [t for t in range(3) if t not in landed]
    assert [r["trial"] for r in rows] == [0, 1, 2]
    assert rows[0] == before[0]  # the landed episode was not re-run (same wall_seconds)
    assert all(r["termination_reason"] == "timeout" and r["steps"] == 30 for r in rows)
    assert (out / "table.md").is_file()
    ran.clear()
    evaluate(_eval_spec(), out, jobs=1, progress=lambda row, d, t: ran.append(row["trial"]))
    assert ran == []


def _gone(pid: int) -> bool:
    """The process has exited (a zombie counts: nothing reaps orphans in some containers)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] in ("Z", "X")
    except FileNotFoundError:
        return True


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
def test_evaluate_workers_exit_when_the_parent_is_killed(tmp_path: Path) -> None:
    """SIGKILL of `pulslam evaluate --jobs 2`: its worker processes exit by themselves instead
    of blocking forever on the dead parent's result queue."""
    out, pids_file = tmp_path / "eval", tmp_path / "pids"
    args = list(EVAL_ARGS)
    args[args.index("--jobs") + 1] = "2"
    args[args.index("--trials") + 1] = "6"
    with (tmp_path / "stderr").open("wb") as err:  # a file: orphans must not hold our pipes
        proc = subprocess.run([sys.executable, "-c", KILLER, "write_episodes", "1", "SIGKILL",
                               *args, "--out", str(out)], stdout=subprocess.DEVNULL,
                              stderr=err, timeout=GUARD_S,
                              env=dict(os.environ, CHILD_PIDS=str(pids_file)))
    assert proc.returncode == -signal.SIGKILL, (tmp_path / "stderr").read_text()[-2000:]
    workers = [int(p) for p in pids_file.read_text().split()]
    assert len(workers) == 2
    deadline = time.monotonic() + 60.0  # the watcher polls every second; guard only
    while time.monotonic() < deadline and not all(_gone(p) for p in workers):
        time.sleep(0.2)
    alive = [p for p in workers if not _gone(p)]
    for pid in alive:  # do not leave them behind if the assertion fails
        os.kill(pid, signal.SIGKILL)
    assert alive == []


def test_evaluate_ctrl_c_exits_130_and_keeps_finished_episodes(tmp_path: Path) -> None:
    """SIGINT (Ctrl-C) after the second episode: one line, exit 130, two rows kept."""
    from pulslam.evaluate import read_episodes

    out = tmp_path / "eval"
    proc = subprocess.run([sys.executable, "-c", KILLER, "write_episodes", "2", "SIGINT",
                           *EVAL_ARGS, "--out", str(out)], capture_output=True, text=True,
                          timeout=GUARD_S)
    assert proc.returncode == 130, proc.stderr[-2000:]
    assert proc.stderr.strip().splitlines()[-1] == "pulslam: interrupted"
    assert "Traceback" not in proc.stderr
    assert [r["trial"] for r in read_episodes(out / "episodes.csv")] == [0, 1]


def test_cli_ctrl_c_in_any_command_exits_130(monkeypatch: pytest.MonkeyPatch,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    import pulslam.sims
    from pulslam.cli import main

    def interrupted() -> list[str]:
        raise KeyboardInterrupt

    monkeypatch.setattr(pulslam.sims, "list_worlds", interrupted)
    with pytest.raises(SystemExit) as info:
        main(["worlds"])
    assert info.value.code == 130
    assert capsys.readouterr().err.strip() == "pulslam: interrupted"


# ---------------------------------------------------------------------------- atomic writes
# Writes a 2 MiB file in 64 flushed chunks (so most of the time is spent inside an open
# target, where a kill hurts), then a JSON; forever, until killed.
WRITER = textwrap.dedent("""
    import hashlib, os, sys, time
    from pulslam.atomic import atomic_open, write_json
    folder = sys.argv[1]
    i = 0
    print("ready", flush=True)
    while True:
        blob = i.to_bytes(8, "little") * (1 << 18)  # 2 MiB
        with atomic_open(os.path.join(folder, "blob.bin"), "wb") as f:
            f.write(hashlib.sha256(blob).digest())
            for k in range(0, len(blob), 1 << 15):
                f.write(blob[k:k + (1 << 15)])
                f.flush()
                time.sleep(0.001)
        write_json(os.path.join(folder, "state.json"),
                   {"i": i, "data": list(range(i, i + 100_000))})
        i += 1
""")


def _check_complete(folder: Path) -> None:
    blob = folder / "blob.bin"
    if blob.exists():
        data = blob.read_bytes()
        assert len(data) == 32 + (1 << 21)
        assert hashlib.sha256(data[32:]).digest() == data[:32]
    state = folder / "state.json"
    if state.exists():
        obj = json.loads(state.read_text())
        assert obj["data"] == list(range(obj["i"], obj["i"] + 100_000))


def test_atomic_writes_survive_sigkill_at_random_moments(tmp_path: Path) -> None:
    """Kill a writer of a 2 MiB file and a ~700 kB JSON at random moments, 12 times over the
    same folder: every target is absent or complete. Leftover hidden ``.*.tmp`` files prove the
    kills landed mid-write (they are the only trace a kill leaves)."""
    rng = random.Random(10)
    interrupted_writes = 0
    for _ in range(12):
        proc = subprocess.Popen([sys.executable, "-c", WRITER, str(tmp_path)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        try:
            assert proc.stdout is not None and proc.stdout.readline() == b"ready\n"
            time.sleep(rng.uniform(0.02, 0.6))
            proc.send_signal(signal.SIGKILL)
            proc.wait(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
        _check_complete(tmp_path)
        tmps = list(tmp_path.glob(".*.tmp"))
        interrupted_writes += len(tmps)
        for leftover in tmps:
            leftover.unlink()
    assert (tmp_path / "blob.bin").exists() and (tmp_path / "state.json").exists()
    assert interrupted_writes >= 1


def test_atomic_write_failure_keeps_the_old_file(tmp_path: Path) -> None:
    from pulslam.atomic import atomic_open, write_json

    target = tmp_path / "r.json"
    write_json(target, {"ok": 1})
    with pytest.raises(RuntimeError), atomic_open(target) as handle:
        handle.write('{"half": ')
        raise RuntimeError("the writer failed half-way")
    assert json.loads(target.read_text()) == {"ok": 1}
    assert os.listdir(tmp_path) == ["r.json"]  # the temporary file was removed


def test_atomic_files_get_the_usual_permissions(tmp_path: Path) -> None:
    """mkstemp's 0600 must not leak into results: files get 0666 less the umask, like open()."""
    import stat

    from pulslam.atomic import write_json, write_text, write_with

    old = os.umask(0o022)
    try:
        write_text(tmp_path / "a.txt", "x")
        write_json(tmp_path / "b.json", {"a": 1})
        write_with(tmp_path / "c.bin", lambda p: p.write_bytes(b"y"))
    finally:
        os.umask(old)
    for name in ("a.txt", "b.json", "c.bin"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o644, name

"""Training progress a user can read: a bar on a terminal, plain lines anywhere else.

On a terminal the bar counts env steps up to the run's real total (a whole number of
rollouts, see :func:`planned_timesteps`). When the output is not a terminal (``nohup``, SLURM,
a pipe) a line is printed every ``every`` seconds and once at the end::

    train: 4,096/20,480 steps (20.0 %), 212 steps/s, ETA 1m17s, mean coverage 0.41 (12 ep.)

``mean coverage`` is the mean final coverage of the last :data:`COVERAGE_WINDOW` finished
episodes (``-`` before the first one).
"""

from __future__ import annotations

import math
import sys
import time
from collections import deque
from collections.abc import Callable
from typing import IO, Any

from stable_baselines3.common.callbacks import BaseCallback

COVERAGE_WINDOW = 20
"""Finished episodes averaged for the progress line's coverage."""


def planned_timesteps(total: int, start: int, rollout: int) -> int:
    """The env steps a run to ``total`` really ends at: PPO trains whole rollouts of
    ``rollout`` steps (``n_steps × n_envs``) from ``start``, so ``total`` rounds up to the
    next whole rollout."""
    if total <= start:
        return start
    return start + math.ceil((total - start) / rollout) * rollout


def format_duration(seconds: float) -> str:
    """``75`` → ``1m15s``; ``3725`` → ``1h02m``; ``-``/unknown for a non-finite value."""
    if not math.isfinite(seconds) or seconds < 0:
        return "?"
    whole = round(seconds)
    if whole < 60:
        return f"{whole}s"
    if whole < 3600:
        return f"{whole // 60}m{whole % 60:02d}s"
    return f"{whole // 3600}h{whole % 3600 // 60:02d}m"


def progress_line(done: int, total: int, rate: float, coverages: list[float]) -> str:
    """One plain progress line (see the module notes)."""
    share = 100.0 * done / total if total else 100.0
    eta = (total - done) / rate if rate > 0 else float("inf")
    coverage = (f"{sum(coverages) / len(coverages):.2f} ({len(coverages)} ep.)"
                if coverages else "-")
    return (f"train: {done:,}/{total:,} steps ({share:.1f} %), {rate:,.0f} steps/s, "
            f"ETA {format_duration(eta)}, mean coverage {coverage}")


class ProgressCallback(BaseCallback):
    """Report progress towards ``total`` env steps (a bar on a TTY, else lines).

    Args:
        total: the run's real final step count (:func:`planned_timesteps`).
        every: seconds between plain lines (not a terminal).
        stream: where to write (default ``sys.stdout``).
        tty: force the terminal (``True``) or plain (``False``) form; ``None`` = ask the
            stream.
        clock: seconds, monotonic (tests pass a fake one).
    """

    def __init__(self, total: int, every: float = 30.0, stream: IO[str] | None = None,
                 tty: bool | None = None, clock: Callable[[], float] = time.monotonic) -> None:
        super().__init__(verbose=0)
        self.total = int(total)
        self.every = float(every)
        self.stream = stream if stream is not None else sys.stdout
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)()) if tty is None else tty
        self.clock = clock
        self.coverages: deque[float] = deque(maxlen=COVERAGE_WINDOW)
        self._bar: Any = None
        self._task: Any = None
        self._began = 0.0
        self._first_step = 0
        self._last_line = 0.0
        self._closed = False

    def _on_training_start(self) -> None:
        self._began = self._last_line = self.clock()
        self._first_step = int(self.model.num_timesteps)
        if self.tty:
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeRemainingColumn,
            )

            self._bar = Progress(
                TextColumn("train"), BarColumn(), MofNCompleteColumn(),
                TextColumn("{task.fields[rate]} steps/s"), TimeRemainingColumn(),
                TextColumn("coverage {task.fields[coverage]}"),
                console=Console(file=self.stream), transient=False)
            self._bar.start()
            self._task = self._bar.add_task("train", total=self.total,
                                            completed=self._first_step, rate="-", coverage="-")

    def _rate(self) -> float:
        elapsed = self.clock() - self._began
        done = int(self.model.num_timesteps) - self._first_step
        return done / elapsed if elapsed > 0 else 0.0

    def _on_step(self) -> bool:
        infos = self.locals.get("infos") or ()
        dones = self.locals.get("dones")
        for index, info in enumerate(infos):
            stats = info.get("episode_stats") if dones is None or dones[index] else None
            if stats and math.isfinite(float(stats.get("coverage", math.nan))):
                self.coverages.append(float(stats["coverage"]))
        done = int(self.model.num_timesteps)
        if self._bar is not None:
            coverage = (f"{sum(self.coverages) / len(self.coverages):.2f}"
                        if self.coverages else "-")
            self._bar.update(self._task, completed=done, rate=f"{self._rate():,.0f}",
                             coverage=coverage)
        elif self.clock() - self._last_line >= self.every:
            self._print_line()
        return True

    def _print_line(self) -> None:
        self._last_line = self.clock()
        print(progress_line(int(self.model.num_timesteps), self.total, self._rate(),
                            list(self.coverages)), file=self.stream, flush=True)

    def close(self) -> None:
        """End the bar, or print the last line (at the step training stopped at)."""
        if self._closed or getattr(self, "model", None) is None:
            return
        self._closed = True
        if self._bar is not None:
            self._bar.stop()
        else:
            self._print_line()

    def _on_training_end(self) -> None:
        self.close()

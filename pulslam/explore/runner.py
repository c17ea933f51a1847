"""The common episode loop: one explorer drives one ``ExplorationRun`` until it ends.

Every method (frontier, RRT, the RL policy) is measured by this same loop, so time, path
length, completeness and collisions mean the same thing for all of them.

Episode end, first match wins:

* the explorer's ``command`` returns ``None``: reason = the explorer's
  ``termination_reason`` attribute if it set one, else ``"finished"``;
* the robot collides and ``stop_on_collision`` (default): ``"collision"``;
* simulated time reaches ``max_time`` (the common time cap): ``"timeout"``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pulslam.errors import InvalidArgumentError
from pulslam.explore.base import Explorer


@dataclass(frozen=True)
class EpisodeResult:
    """How one episode went.

    Attributes:
        metrics: the run's ``EpisodeMetrics`` at the end (time_s, path_m, completeness,
            coverage, collisions, steps, ate_rmse).
        termination_reason: ``"finished"``, ``"timeout"``, ``"collision"``, or an explorer's
            own reason (``"stuck"``, ``"stagnation"``, …).
        wall_seconds: wall-clock duration of the loop.
        explorer_seconds: wall-clock time spent inside ``explorer.command``.
        trace: the episode's :class:`pulslam.trace.Trace` when ``run_episode`` was asked to
            record one, else ``None``.
    """

    metrics: Any
    termination_reason: str
    wall_seconds: float
    explorer_seconds: float = 0.0
    trace: Any = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary: the metrics' fields plus the reason and timings."""
        m = self.metrics
        if hasattr(m, "to_dict"):
            data = dict(m.to_dict())
        elif hasattr(m, "__dataclass_fields__"):
            data = {k: getattr(m, k) for k in m.__dataclass_fields__}
        elif hasattr(m, "model_dump"):
            data = m.model_dump()
        else:
            data = dict(vars(m))
        data["termination_reason"] = self.termination_reason
        data["wall_seconds"] = self.wall_seconds
        data["explorer_seconds"] = self.explorer_seconds
        return data



def run_episode(
    run: Any,
    explorer: Explorer,
    max_time: float = 1000.0,
    on_step: Callable[[Any, Any], None] | None = None,
    stop_on_collision: bool = True,
    trace: bool = False,
    trace_meta: dict[str, Any] | None = None,
) -> EpisodeResult:
    """Drive ``run`` (already reset) with ``explorer`` until the episode ends.

    Args:
        run: an :class:`pulslam.run.ExplorationRun` freshly constructed or reset.
        explorer: any :class:`Explorer`; its ``reset(run)`` is called first.
        max_time: simulated seconds after which the episode ends with ``"timeout"``.
        on_step: ``on_step(run, report)`` after every step (progress bars, recorders).
        stop_on_collision: end with ``"collision"`` at the first collision.
        trace: record a :class:`pulslam.trace.Trace` of every step (``result.trace``).
        trace_meta: what ran (world, method, seed, …), saved with the trace.

    Raises:
        InvalidArgumentError: ``max_time`` is not positive, or the explorer returns a
            command that is not two finite numbers.
    """
    if not (max_time > 0 and math.isfinite(max_time)):
        raise InvalidArgumentError(f"max_time must be a positive number of s, got {max_time!r}")
    t_wall = time.perf_counter()
    explorer_s = 0.0
    explorer.reset(run)
    recorder = _recorder(run, explorer, trace_meta) if trace else None
    reason = "timeout"
    seen = False  # whether the explorer saw the final state (it ended the episode)
    while run.time < max_time - 1e-9:
        t0 = time.perf_counter()
        cmd = explorer.command(run)
        explorer_s += time.perf_counter() - t0
        if cmd is None:
            reason = getattr(explorer, "termination_reason", None) or "finished"
            seen = True
            break
        try:
            v, omega = (float(cmd[0]), float(cmd[1]))
        except (TypeError, ValueError, IndexError):
            raise InvalidArgumentError(
                f"explorer {type(explorer).__name__} returned {cmd!r}, not (v, omega)"
            ) from None
        if not (math.isfinite(v) and math.isfinite(omega)):
            raise InvalidArgumentError(
                f"explorer {type(explorer).__name__} returned a non-finite command {cmd!r}"
            )
        if recorder is not None:
            recorder.record((v, omega), _last_action(explorer))
        report = run.step(v, omega)
        if on_step is not None:
            on_step(run, report)
        if stop_on_collision and bool(getattr(report, "collided", False)):
            reason = "collision"
            break
    if recorder is not None:
        recorder.record(None, agent_saw_it=seen)
        recorder.finish(reason)
    return EpisodeResult(
        metrics=run.metrics(),
        termination_reason=reason,
        wall_seconds=time.perf_counter() - t_wall,
        explorer_seconds=explorer_s,
        trace=None if recorder is None else recorder.trace(),
    )


def _recorder(run: Any, explorer: Explorer, meta: dict[str, Any] | None) -> Any:
    from pulslam.trace import EpisodeTrace

    return EpisodeTrace(run, getattr(explorer, "agent", None), meta)


def _last_action(explorer: Explorer) -> int | None:
    """The discrete action behind the latest command, for explorers that keep a list of
    them (the policy explorer's ``actions``)."""
    actions = getattr(explorer, "actions", None)
    return int(actions[-1]) if isinstance(actions, list) and actions else None

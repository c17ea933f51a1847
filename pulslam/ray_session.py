"""Ray, the optional extra behind ``--executor ray``: imported on demand, one session per run.

Both executors that use it (``pulslam.evaluation.executors`` for episodes and
``pulslam.sweep.executors`` for training cells) start a local Ray instance with a given
number of CPUs, or connect to the cluster at ``address``, and shut down only what they
started: an already initialised Ray (a notebook, a Ray job) is used as it is and left running.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from pulslam.errors import InvalidArgumentError


def import_ray() -> Any:
    """``import ray``, or :class:`InvalidArgumentError` saying how to install it."""
    try:
        import ray
    except ImportError:
        raise InvalidArgumentError(
            "executor 'ray' needs the optional extra: pip install 'pulslam[ray]'") from None
    return ray


@contextmanager
def ray_session(address: str | None, local_cpus: int, cluster_logs: bool) -> Iterator[Any]:
    """The ``ray`` module, initialised for the block.

    Args:
        address: a Ray cluster to connect to; ``None`` or empty starts a local instance.
        local_cpus: CPUs of a local instance.
        cluster_logs: forward the cluster workers' output to this process (a local
            instance never does: its workers would interleave with the caller's output).
    """
    ray = import_ray()
    started_here = not ray.is_initialized()
    if started_here:
        if address:
            ray.init(address=address, log_to_driver=cluster_logs)
        else:
            ray.init(num_cpus=local_cpus, include_dashboard=False, log_to_driver=False)
    try:
        yield ray
    finally:
        if started_here:
            ray.shutdown()

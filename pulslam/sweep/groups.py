"""Group training run folders by a setting, for curves with a band over seeds.

:func:`group_runs` takes sweep folders (every cell with finished episodes) and run folders,
and groups them by ``key``, looked up in order:

1. the sweep axis of that name (``variant``, ``seed``, or an override axis by its config key
   such as ``reward.eta``), for runs that are cells of a sweep;
2. the run's ``run.json`` settings (``variant``, ``world``, ``backend``, ``seed``, ``n_envs``,
   ``preset`` …);
3. a dotted key of the run's resolved config (``lsd.alpha``, ``reward.kind``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pulslam.errors import InvalidArgumentError, ResultsError
from pulslam.sweep.record import SWEEP_FILE, cell_order, read_sweep
from pulslam.sweep.spec import format_value


def _run_folders(paths: Sequence[str | os.PathLike[str]]) -> list[tuple[Path, dict[str, Any]]]:
    """``(run folder, sweep axis values)`` of every run under ``paths``, in order."""
    runs: list[tuple[Path, dict[str, Any]]] = []
    for raw in paths:
        path = Path(raw)
        if (path / SWEEP_FILE).is_file():
            record = read_sweep(path)
            for name in cell_order(record):
                entry = record["cells"][name]
                if (path / name / "episodes.csv").is_file():
                    axes = {k[len("set."):] if k.startswith("set.") else k: v
                            for k, v in entry.get("axes", {}).items()}
                    runs.append((path / name, axes))
        elif (path / "run.json").is_file():
            runs.append((path, {}))
        else:
            raise ResultsError(f"{path}: neither a sweep folder ({SWEEP_FILE}) nor a training "
                               "run folder (run.json)")
    if not runs:
        raise ResultsError(f"no run with episodes in {', '.join(str(p) for p in paths)}")
    return runs


def _lookup(run_dir: Path, axes: dict[str, Any], key: str) -> Any:
    if key in axes:
        return axes[key]
    try:
        info = json.loads((run_dir / "run.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:
        raise ResultsError(f"{run_dir / 'run.json'}: cannot be read ({err})") from None
    if key in info and key != "config":
        return info[key]
    node: Any = info.get("config", {})
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            known = sorted([*axes, *(k for k in info if k != "config")])
            raise InvalidArgumentError(
                f"group key {key!r}: {run_dir} has no such sweep axis, run setting or config "
                f"key; try one of {', '.join(known)} or a dotted config key such as lsd.alpha")
        node = node[part]
    return node


def group_runs(paths: Sequence[str | os.PathLike[str]], key: str) -> dict[str, list[Path]]:
    """``{value of key: [run folders]}`` over the runs under ``paths`` (see module notes), in
    order of first appearance."""
    groups: dict[str, list[Path]] = {}
    for run_dir, axes in _run_folders(paths):
        value = _lookup(run_dir, axes, key)
        label = value if isinstance(value, str) else format_value(value)
        groups.setdefault(label, []).append(run_dir)
    return groups

"""Where a training run folder keeps its checkpoints, readable without the training stack.

:func:`latest_checkpoint` is what the policy explorer needs to load "the newest checkpoint of
a run folder"; it lives here so that ``pulslam.explore`` does not import
``pulslam.training`` (which imports the explorers).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from pulslam.errors import CheckpointError

CHECKPOINT_DIR = "checkpoints"
"""Sub-folder of a run folder that holds the checkpoints."""
LATEST_FILE = "latest.json"
"""Metadata file in :data:`CHECKPOINT_DIR` naming the newest complete checkpoint."""


def read_json(path: Path) -> dict[str, Any]:
    """Read a JSON object; :class:`CheckpointError` naming the file if it is missing/broken."""
    if not path.is_file():
        raise CheckpointError(f"{path}: not found")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as err:
        raise CheckpointError(f"{path}: not valid JSON ({err or 'nested too deeply'})") from None
    if not isinstance(data, dict):
        raise CheckpointError(f"{path}: expected a JSON object")
    return data


def latest_checkpoint(run_dir: Path) -> tuple[Path, dict[str, Any]]:
    """``(model file, metadata)`` of the newest complete checkpoint in ``run_dir``.

    Raises:
        CheckpointError: the folder holds no checkpoint, or its files are missing/broken.
    """
    latest = run_dir / CHECKPOINT_DIR / LATEST_FILE
    if not latest.is_file():
        raise CheckpointError(
            f"{run_dir} holds no checkpoint ({CHECKPOINT_DIR}/{LATEST_FILE} missing)"
        )
    meta = read_json(latest)
    name = meta.get("model")
    if not isinstance(name, str) or not isinstance(meta.get("timestep"), int):
        raise CheckpointError(f"{latest}: lacks 'model' or 'timestep'")
    model_path = run_dir / CHECKPOINT_DIR / Path(name).name
    if not model_path.is_file():
        raise CheckpointError(f"{latest}: points at {model_path.name}, which is missing")
    return model_path, meta

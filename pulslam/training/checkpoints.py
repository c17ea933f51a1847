"""Run folders and atomic checkpoints.

A training run folder holds::

    run.json                 what was trained: variant, world, backend, seed, n_envs, config,
                             git revision, package versions (written when the run starts)
    config.yaml              the resolved config (for ``--config`` reuse and the explorer)
    episodes.csv             one row per finished episode (:mod:`pulslam.training.episodes`)
    tb/PPO_1/                TensorBoard event files
    checkpoints/
      step_000012288.zip     SB3 model (policy, optimiser state, num_timesteps)
      step_000012288.json    its metadata: timestep, episodes, run metadata
      latest.json            the newest complete checkpoint (written last)
    model.zip, model.json    the final model once training finished

Every file is written to a temporary name in the same folder and renamed into place, and
``latest.json`` is replaced only after its model file is complete, so a kill at any moment
leaves the previous checkpoint usable.

Resuming reads a checkpoint **without unpickling**: the model is rebuilt from the run's
config, ``policy.pth`` and ``policy.optimizer.pth`` are read with
``torch.load(weights_only=True)`` through :mod:`pulslam.safezip`, and the counters
(``num_timesteps`` …) come from the checkpoint's own JSON. SB3's ``data`` entry, which
``PPO.load`` would unpickle with cloudpickle, is never read. A checkpoint that cannot be read
(a truncated zip) is skipped for the previous one, with a warning.
"""

from __future__ import annotations

import logging
import platform
import subprocess
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any

from pulslam.atomic import write_json, write_with
from pulslam.errors import CheckpointError

# Re-exported: the run-folder layout lives in pulslam.runfolder (readable by the explorers).
from pulslam.runfolder import (  # noqa: F401
    CHECKPOINT_DIR,
    LATEST_FILE,
    latest_checkpoint,
    read_json,
)

RUN_FILE = "run.json"
CONFIG_FILE = "config.yaml"
EPISODES_FILE = "episodes.csv"

FINAL_MODEL = "model.zip"
FINAL_META = "model.json"
TB_DIR = "tb"

PACKAGES: tuple[str, ...] = (
    "pulslam",
    "numpy",
    "torch",
    "stable_baselines3",
    "gymnasium",
    "gtsam",
    "kiss-icp",
    "pydantic",
)
"""Distributions whose versions every checkpoint records."""

# Run settings that must not change on --resume (the config is compared separately).
RESUME_FIXED: tuple[str, ...] = ("variant", "world", "backend", "seed", "n_envs")

POLICY_MEMBER = "policy.pth"
OPTIMIZER_MEMBER = "policy.optimizer.pth"

log = logging.getLogger(__name__)


def package_versions() -> dict[str, str]:
    """``{distribution: version}`` of :data:`PACKAGES` (``"missing"`` if not installed)."""
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "missing"
    return out


def git_revision() -> str:
    """``HEAD`` of the repository holding this package, ``+dirty`` if modified, else ``unknown``."""
    here = Path(__file__).resolve().parent
    try:
        rev = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=10,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
            capture_output=True, text=True, timeout=10, check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return f"{rev}+dirty" if dirty else rev or "unknown"


def now_utc() -> str:
    """ISO-8601 UTC timestamp, seconds precision."""
    return datetime.now(timezone.utc).replace(microsecond=0).isoformat()


def checkpoint_name(timestep: int) -> str:
    """File stem of the checkpoint at ``timestep``: ``step_000012288``."""
    return f"step_{int(timestep):09d}"


def save_checkpoint(model: Any, run_dir: Path, info: dict[str, Any], keep: int) -> Path:
    """Atomically save ``model`` and its metadata; point ``latest.json`` at it; prune old ones.

    Args:
        model: an SB3 algorithm (``model.save(path)`` and ``model.num_timesteps``).
        info: JSON-serialisable metadata (run settings, config, episodes so far, …); the
            timestep, time and model file name are added.
        keep: how many checkpoints to keep (the newest).

    Returns:
        the model file written.
    """
    ckpt_dir = run_dir / CHECKPOINT_DIR
    ckpt_dir.mkdir(parents=True, exist_ok=True)
    timestep = int(model.num_timesteps)
    stem = checkpoint_name(timestep)
    model_path = ckpt_dir / f"{stem}.zip"
    write_with(model_path, lambda tmp: model.save(tmp))
    meta = dict(info, timestep=timestep, saved=now_utc(), model=model_path.name,
                trainer_state=trainer_state(model))
    write_json(ckpt_dir / f"{stem}.json", meta)
    write_json(ckpt_dir / LATEST_FILE, meta)
    _prune(ckpt_dir, keep, protect=stem)
    return model_path


def _prune(ckpt_dir: Path, keep: int, protect: str) -> None:
    stems = sorted(p.stem for p in ckpt_dir.glob("step_*.zip"))
    for stem in stems[:-keep] if keep < len(stems) else []:
        if stem == protect:
            continue
        for suffix in (".zip", ".json"):
            (ckpt_dir / f"{stem}{suffix}").unlink(missing_ok=True)


def trainer_state(model: Any) -> dict[str, int]:
    """The counters a resume restores besides the weights (JSON, written beside the zip)."""
    return {"num_timesteps": int(model.num_timesteps),
            "n_updates": int(getattr(model, "_n_updates", 0)),
            "episode_num": int(getattr(model, "_episode_num", 0))}


def _checkpoint_candidates(run_dir: Path) -> list[Path]:
    """Metadata files to try, newest first: ``latest.json``, then ``step_*.json`` by step."""
    ckpt_dir = run_dir / CHECKPOINT_DIR
    steps = sorted(ckpt_dir.glob("step_*.json"), reverse=True)
    return [ckpt_dir / LATEST_FILE, *steps]


def usable_checkpoint(run_dir: Path) -> tuple[Path, dict[str, Any], dict[str, Any]]:
    """``(model file, metadata, weights)`` of the newest checkpoint that reads completely.

    ``weights`` holds the ``policy`` and ``optimizer`` state dicts, read weights-only. A
    checkpoint whose files are missing, truncated or not plain weights is skipped for the
    previous one (a warning names it).

    Raises:
        CheckpointError: no checkpoint in ``run_dir`` can be read.
    """
    from pulslam.safezip import load_torch_member

    problems: list[str] = []
    tried: set[str] = set()
    for meta_path in _checkpoint_candidates(run_dir):
        if not meta_path.is_file():
            continue
        try:
            meta = read_json(meta_path)
            name, step = meta.get("model"), meta.get("timestep")
            if not isinstance(name, str) or not isinstance(step, int) or isinstance(step, bool):
                raise CheckpointError(f"{meta_path}: lacks 'model' or 'timestep'")
            model_path = run_dir / CHECKPOINT_DIR / Path(name).name
            if model_path.name in tried:
                continue
            tried.add(model_path.name)
            if not model_path.is_file():
                raise CheckpointError(f"{meta_path}: points at {model_path.name}, which is "
                                      "missing")
            weights = {"policy": load_torch_member(model_path, POLICY_MEMBER),
                       "optimizer": load_torch_member(model_path, OPTIMIZER_MEMBER)}
        except CheckpointError as err:
            problems.append(str(err))
            continue
        for problem in problems:
            log.warning("pulslam: warning: skipped a checkpoint: %s; resuming from %s",
                        problem, model_path.name)
        return model_path, meta, weights
    if not problems:
        raise CheckpointError(
            f"{run_dir} holds no checkpoint ({CHECKPOINT_DIR}/{LATEST_FILE} missing)"
        )
    raise CheckpointError(f"{run_dir}: no checkpoint can be read ({problems[0]})")


def restore_checkpoint(model: Any, weights: dict[str, Any], meta: dict[str, Any]) -> None:
    """Load ``weights`` (from :func:`usable_checkpoint`) and the counters into a fresh model.

    ``model`` is an SB3 PPO built from the run's config; afterwards it continues training
    as one loaded by ``PPO.load`` would (same weights, optimiser moments and step counters).
    """
    source = meta.get("model", "checkpoint")
    try:
        model.policy.load_state_dict(weights["policy"], strict=True)
        model.policy.optimizer.load_state_dict(weights["optimizer"])
    except (RuntimeError, TypeError, ValueError, KeyError) as err:
        raise CheckpointError(f"{source}: weights do not fit the run's network "
                              f"({str(err).splitlines()[0]})") from None
    state = meta.get("trainer_state") if isinstance(meta.get("trainer_state"), dict) else {}
    model.num_timesteps = int(meta["timestep"])
    model._n_updates = _count(state, "n_updates")
    model._episode_num = _count(state, "episode_num")


def _count(state: dict[str, Any], key: str) -> int:
    value = state.get(key)
    return value if isinstance(value, int) and not isinstance(value, bool) and value >= 0 else 0


def save_final(model: Any, run_dir: Path, info: dict[str, Any]) -> Path:
    """Atomically write ``model.zip`` and ``model.json`` (the finished run)."""
    path = run_dir / FINAL_MODEL
    write_with(path, lambda tmp: model.save(tmp))
    write_json(run_dir / FINAL_META, dict(info, timestep=int(model.num_timesteps),
                                          saved=now_utc(), model=FINAL_MODEL))
    return path


def config_differences(old: dict[str, Any], new: dict[str, Any], prefix: str = "") -> list[str]:
    """Dotted keys whose values differ between two nested config dicts."""
    keys = sorted(set(old) | set(new))
    out: list[str] = []
    for key in keys:
        a, b = old.get(key), new.get(key)
        where = f"{prefix}{key}"
        if isinstance(a, dict) and isinstance(b, dict):
            out += config_differences(a, b, where + ".")
        elif a != b:
            out.append(where)
    return out

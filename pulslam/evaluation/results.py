"""The results folder of an evaluation: its layout, what a re-run may reuse, its identity.

Layout (``out``):

* ``.pulslam-results.json`` — the results marker (:mod:`pulslam.outputs`).
* ``run.json`` — the arguments, each policy's :func:`policy_digest` and a digest of every
  input's *content* (the resolved config, each world): a re-run with other arguments, or with
  an edited config or world file behind the same path, is refused.
* ``episodes.csv`` — one row per finished episode (rewritten atomically after each).
* ``episodes/<label>/<method>/trial_<k>.npz`` — curves, trajectories and the final map of
  each episode; ``<label>`` is the world's distinct label
  (:func:`pulslam.evaluation.spec.world_labels`).

A re-run reuses an episode only when its row is complete and consistent with the spec and its
arrays load (weights-only ``numpy.load``) with every expected array; any other episode is
run again, with a warning naming the file.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import logging
import math
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

from pulslam.atomic import write_bytes, write_json, write_text
from pulslam.errors import ResultsError
from pulslam.evaluation.spec import SEED_RULE, EvalSpec, trial_seed, world_labels
from pulslam.evaluation.trial import ARRAY_KEYS, EPISODE_COLUMNS
from pulslam.provenance import config_digest, world_digest  # noqa: F401  (re-exported)

RUN_FILE = "run.json"
EPISODES_FILE = "episodes.csv"
INT_COLUMNS = ("trial", "seed", "collisions", "steps")
FLOAT_COLUMNS = ("time_s", "path_m", "completeness", "completeness_free", "coverage",
                 "wall_seconds", "ate_m")

log = logging.getLogger(__name__)


def episode_file(out: Path, label: str, method: str, trial: int) -> Path:
    """The arrays file of one episode; ``label`` is the world's label."""
    return Path(out) / "episodes" / label / method / f"trial_{int(trial):03d}.npz"


def save_arrays(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write an episode's arrays atomically (compressed ``.npz``)."""
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    write_bytes(path, buffer.getvalue())


def load_arrays(path: Path) -> dict[str, np.ndarray]:
    """The arrays of one ``.npz`` file, never unpickled (``allow_pickle=False``)."""
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def check_arrays(path: Path) -> str | None:
    """Why the episode arrays at ``path`` cannot be reused, or ``None`` if they can."""
    if not path.is_file():
        return "missing"
    try:
        arrays = load_arrays(path)
    except Exception as err:  # truncated zip, object arrays, not an npz: numpy raises many
        return f"cannot be read ({str(err).splitlines()[0] if str(err) else type(err).__name__})"
    missing = [k for k in ARRAY_KEYS if k not in arrays]
    if missing:
        return f"lacks {', '.join(missing)}"
    curve = arrays["curve"]
    if curve.dtype.kind != "f" or curve.ndim != 2 or curve.shape[1] != 3:
        return "holds no (N, 3) float coverage curve"
    return None


def read_episodes(path: Path) -> list[dict[str, Any]]:
    """Rows of an ``episodes.csv`` with numeric columns converted (strict).

    Raises:
        ResultsError: naming the file and line, for a file that is not UTF-8 CSV with the
            expected columns or a row whose numbers do not parse.
    """
    rows, problems = _parse_episodes(Path(path))
    if problems:
        raise ResultsError(problems[0])
    return rows


def _parse_episodes(path: Path) -> tuple[list[dict[str, Any]], list[str]]:
    """``(rows that parse, one message per row that does not)``; a broken file raises."""
    if not path.is_file():
        return [], []
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ResultsError(f"{path}: not UTF-8 text; use another folder") from None
    reader = csv.DictReader(io.StringIO(text, newline=""))
    if reader.fieldnames is None:
        return [], []
    header = tuple(reader.fieldnames)
    if header not in (EPISODE_COLUMNS, EPISODE_COLUMNS[:-1]):  # older files: no command
        raise ResultsError(f"{path}: header must be {','.join(EPISODE_COLUMNS)}; "
                           "use another folder")
    rows, problems = [], []
    for line, raw in enumerate(reader, start=2):
        try:
            rows.append(_parse_row(raw))
        except ValueError as err:
            problems.append(f"{path}: line {line}: {err}")
    return rows, problems


def _parse_row(raw: dict[str | None, Any]) -> dict[str, Any]:
    if None in raw or any(v is None for v in raw.values()):
        raise ValueError("wrong number of fields")
    row: dict[str, Any] = {"command": "", **{k: v for k, v in raw.items() if k is not None}}
    for key in INT_COLUMNS:
        try:
            row[key] = int(row[key])
        except ValueError:
            raise ValueError(f"{key} {row[key]!r} is not an integer") from None
    for key in FLOAT_COLUMNS:
        try:
            row[key] = float(row[key])
        except ValueError:
            raise ValueError(f"{key} {row[key]!r} is not a number") from None
        if key != "ate_m" and not math.isfinite(row[key]):
            raise ValueError(f"{key} {row[key]!r} is not finite")
    return row


def reusable_episodes(out: Path, spec: EvalSpec) -> dict[tuple[str, str, int], dict[str, Any]]:
    """The finished episodes of ``out`` a re-run of ``spec`` may keep, by (world, method,
    trial). Every other row is dropped with a warning naming the file; its episode runs
    again."""
    rows, problems = _parse_episodes(Path(out) / EPISODES_FILE)
    labels = world_labels(spec.worlds)
    kept: dict[tuple[str, str, int], dict[str, Any]] = {}
    for row in rows:
        key = (row["world"], row["method"], row["trial"])
        if row["world"] not in labels or row["method"] not in spec.methods or not (
            0 <= row["trial"] < spec.trials
        ):
            problems.append(f"{out / EPISODES_FILE}: a row for {key} that this run does not "
                            "hold")
            continue
        if row["seed"] != trial_seed(spec.seed, row["trial"]):
            problems.append(f"{out / EPISODES_FILE}: {key} has seed {row['seed']}, not the "
                            "trial's seed")
            continue
        if key in kept:
            problems.append(f"{out / EPISODES_FILE}: {key} appears twice")
            continue
        arrays = episode_file(out, labels[row["world"]], row["method"], row["trial"])
        why = check_arrays(arrays)
        if why == "missing":  # a kill between the arrays and the row: re-run quietly
            continue
        if why is not None:
            problems.append(f"{arrays}: {why}")
            continue
        kept[key] = row
    for problem in problems:
        log.warning("pulslam: warning: %s; that episode runs again", problem)
    return kept


def write_episodes(path: Path, rows: Iterable[dict[str, Any]], spec: EvalSpec) -> None:
    """Write rows atomically, sorted in table order (so any ``jobs`` gives the same file)."""
    ordered = sorted(rows, key=row_order(spec))
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=EPISODE_COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in ordered:
        writer.writerow({k: row[k] for k in EPISODE_COLUMNS})
    write_text(path, buffer.getvalue())


def row_order(spec: EvalSpec) -> Callable[[dict[str, Any]], tuple[int, int, int]]:
    """Sort key of rows in table order (world, method, trial as listed in ``spec``)."""
    worlds = {w: i for i, w in enumerate(spec.worlds)}
    methods = {m: i for i, m in enumerate(spec.methods)}
    return lambda r: (worlds[r["world"]], methods[r["method"]], int(r["trial"]))


def run_identity(spec: EvalSpec, policy_digests: dict[str, str],
                 input_digests: dict[str, Any]) -> dict[str, Any]:
    """What ``run.json`` records: the spec, the rule of the trial seeds, the policies' and the
    inputs' digests."""
    return {**spec.to_json(), "trial_seeds": SEED_RULE, "policy_digests": policy_digests,
            "input_digests": input_digests}


def check_run_json(out: Path, wanted: dict[str, Any]) -> None:
    """Write ``run.json`` in a new folder; in an old one refuse a run of other arguments or
    other inputs (naming what differs)."""
    path = Path(out) / RUN_FILE
    if not path.is_file():
        if (Path(out) / EPISODES_FILE).exists():
            raise ResultsError(f"{out}: has {EPISODES_FILE} but no {RUN_FILE}; "
                               "use another folder")
        write_json(path, wanted)
        return
    try:
        found = json.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise ResultsError(f"{path}: not UTF-8 text; use another folder") from None
    except (json.JSONDecodeError, RecursionError):
        raise ResultsError(f"{path}: not valid JSON; use another folder") from None
    if not isinstance(found, dict):
        raise ResultsError(f"{path}: expected a JSON object, got a {type(found).__name__}; "
                           "use another folder")
    if found == wanted:
        return
    changed = _changed_inputs(found.get("input_digests"), wanted["input_digests"])
    diff = sorted(k for k in set(found) | set(wanted)
                  if k != "input_digests" and found.get(k) != wanted.get(k))
    if not changed and found.get("input_digests") != wanted["input_digests"]:
        diff.append("input_digests")  # a folder from before inputs were recorded
    parts = [f"different arguments ({', '.join(diff)})"] if diff else []
    if changed:
        parts.append(f"other content of {', '.join(changed)} (edited since?)")
    raise ResultsError(f"{out}: holds results of {' and '.join(parts)}; use another folder, "
                       "or the same arguments and inputs")


def _changed_inputs(found: Any, wanted: dict[str, Any]) -> list[str]:
    if not isinstance(found, dict):
        return []
    changed = ["the config"] if found.get("config") != wanted["config"] else []
    worlds = found.get("worlds") if isinstance(found.get("worlds"), dict) else {}
    changed += [f"world {w!r}" for w, d in wanted["worlds"].items() if worlds.get(w) != d]
    return changed


def policy_digest(model: str) -> str:
    """SHA-256 of a policy's weights file and of the config it acts with (its LSD stop too).

    ``run.json`` records it per policy method, so a results folder made with other weights
    (say, before a shipped policy was retrained) is refused instead of silently resumed.
    """
    from pulslam.explore.policy import load_policy

    loaded = load_policy(model)
    h = hashlib.sha256(Path(loaded.source).read_bytes())
    h.update(loaded.config.model_dump_json().encode())
    return h.hexdigest()

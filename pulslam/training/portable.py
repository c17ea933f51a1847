"""Run folders that can move: a training world given as a file travels inside the run folder.

A world given by name (``env1``, ``generated:rooms``) is portable already and is recorded as
given. Every *file* entry of the world (``maps/lab.yaml``, or one entry of a comma-separated
list) is copied into the run folder as a ROS map (``worlds/<k>-<stem>.yaml`` + ``.pgm``, which
loads to the same world) and recorded in ``run.json`` under ``world_files`` with the SHA-256 of
its content. Training reads the copies, so ``--resume`` works from any directory, after the
folder was moved, and after the original file was edited or deleted.

Run folders written before ``world_files`` existed keep the world as the path typed when they
started; they resume from that directory, as before.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from pulslam.errors import CheckpointError

WORLDS_DIR = "worlds"
"""Sub-folder of a run folder holding its copies of the world files."""

WORLD_FILES_KEY = "world_files"
"""``run.json`` key: one record per copied world file (``entry``, ``file``, ``digest``)."""

_GENERATED = "generated:"


def world_entries(world: str) -> list[str]:
    """The entries of a world spec: one, or the items of a comma-separated list (as
    :func:`pulslam.worldsource.resolve_world_source` splits it)."""
    if world.startswith(_GENERATED) or ("," in world and not os.path.exists(world)):
        return [part.strip() for part in world.split(",")]
    return [world]


def _is_file_entry(entry: str) -> bool:
    from pulslam.sims import list_worlds

    return (not entry.startswith(_GENERATED) and entry not in list_worlds()
            and os.path.isfile(entry))


def copy_world_files(world: str, run_dir: Path) -> list[dict[str, str]]:
    """Copy each file entry of ``world`` into ``run_dir/worlds``; return their records.

    A copy that would not load to the very same world (a field a ROS map cannot carry) is
    not made; that entry stays the absolute path of the original.
    """
    from pulslam.provenance import world_digest
    from pulslam.sims import load_world
    from pulslam.sims.formats import save_ros_map

    records = []
    for index, entry in enumerate(world_entries(world)):
        if not _is_file_entry(entry):
            continue
        original = load_world(entry)
        digest = world_digest(original)
        stem = run_dir / WORLDS_DIR / f"{index}-{Path(entry).stem}"
        stem.parent.mkdir(parents=True, exist_ok=True)
        _, yaml_path = save_ros_map(original, stem)
        if world_digest(load_world(str(yaml_path))) != digest:
            for suffix in (".yaml", ".pgm"):
                stem.with_name(stem.name + suffix).unlink(missing_ok=True)
            records.append({"entry": entry, "file": str(Path(entry).resolve()),
                            "digest": digest})
            continue
        records.append({"entry": entry, "file": f"{WORLDS_DIR}/{yaml_path.name}",
                        "digest": digest})
    return records


def training_world(run_info: dict[str, Any], run_dir: Path) -> str:
    """The world spec training reads: ``run_info["world"]`` with each recorded file entry
    replaced by its copy in ``run_dir`` (an absolute path, so worker processes find it).

    Raises:
        CheckpointError: a copy is missing or holds other content than recorded; or, for a
            run folder without copies, a world file that is not found from this directory.
    """
    from pulslam.provenance import world_digest
    from pulslam.sims import load_world

    world = str(run_info["world"])
    records = run_info.get(WORLD_FILES_KEY)
    if not isinstance(records, list):  # an older run folder: the path as typed
        for entry in world_entries(world):
            if (not entry.startswith(_GENERATED) and not os.path.isabs(entry)
                    and Path(entry).suffix and not os.path.exists(entry)):
                raise CheckpointError(
                    f"{run_dir / 'run.json'}: the run's world {entry!r} is a path relative to "
                    f"the directory the run started in and is not found from {os.getcwd()}; "
                    "resume from that directory")
        return world
    by_entry = {r.get("entry"): r for r in records if isinstance(r, dict)}
    resolved = []
    for entry in world_entries(world):
        record = by_entry.get(entry)
        if record is None:
            resolved.append(entry)
            continue
        path = Path(str(record.get("file", "")))
        path = path if path.is_absolute() else Path(run_dir).resolve() / path
        try:
            found = world_digest(load_world(str(path)))
        except Exception as err:  # a missing or unreadable copy: say which, not how
            raise CheckpointError(f"{path}: the run's copy of world {entry!r} cannot be read "
                                  f"({str(err).splitlines()[0]})") from None
        if found != record.get("digest"):
            raise CheckpointError(f"{path}: the run's copy of world {entry!r} holds other "
                                  "content than recorded in run.json (edited since?)")
        resolved.append(str(path))
    return ",".join(resolved)

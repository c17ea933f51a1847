"""``pulslam.atomic.write_with``: the path-only writers' twin of ``atomic_open``."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from pulslam.atomic import write_bytes, write_with


def test_write_with_gives_the_writer_a_sibling_with_the_targets_suffix(tmp_path: Path) -> None:
    seen: list[Path] = []

    def writer(path: Path) -> None:
        seen.append(path)
        path.write_bytes(b"new")

    write_with(tmp_path / "fig.png", writer)
    assert seen[0].parent == tmp_path and seen[0].suffix == ".png"
    assert seen[0].name.startswith(".fig.") and seen[0] != tmp_path / "fig.png"
    assert (tmp_path / "fig.png").read_bytes() == b"new"
    assert os.listdir(tmp_path) == ["fig.png"]


def test_write_with_failure_keeps_the_old_file_and_removes_the_temporary(tmp_path: Path) -> None:
    target = tmp_path / "model.zip"
    write_bytes(target, b"old")

    def failing(path: Path) -> None:
        path.write_bytes(b"half")
        raise RuntimeError("the writer failed half-way")

    with pytest.raises(RuntimeError, match="half-way"):
        write_with(target, failing)
    assert target.read_bytes() == b"old"
    assert os.listdir(tmp_path) == ["model.zip"]


def test_atomic_writes_create_missing_folders(tmp_path: Path) -> None:
    write_bytes(tmp_path / "a" / "b" / "c.bin", b"x")
    write_with(tmp_path / "d" / "e.txt", lambda p: p.write_text("y"))
    assert (tmp_path / "a" / "b" / "c.bin").read_bytes() == b"x"
    assert (tmp_path / "d" / "e.txt").read_text() == "y"

"""``pulslam worlds`` and ``pulslam show``: output values, written figures, one-line errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from pulslam.cli import main
from pulslam.plots.worlds import scale_bar_length, world_image


def test_worlds_lists_every_builtin_world_with_its_free_area(capsys, builtin_worlds) -> None:
    main(["worlds"])
    out = capsys.readouterr().out
    for name, world in builtin_worlds.items():
        line = next(ln for ln in out.splitlines() if f" {name} " in ln)
        assert f"{world.free_area:.1f}" in line


def test_show_writes_a_png(tmp_path: Path, capsys) -> None:
    out = tmp_path / "env1.png"
    main(["show", "env1", "--out", str(out)])
    with Image.open(out) as im:
        assert im.format == "PNG"
        width, height = im.size
    assert width > 2 * height  # env1 is a long room
    assert "free area 43.4" in capsys.readouterr().out


def test_show_accepts_files_and_a_start(tmp_path: Path) -> None:
    img = np.full((40, 60), 254, dtype=np.uint8)
    img[0, :] = img[-1, :] = img[:, 0] = img[:, -1] = 0
    Image.fromarray(img, mode="L").save(tmp_path / "plan.png")
    out = tmp_path / "plan_world.png"
    main(["show", str(tmp_path / "plan.png"), "--resolution", "0.05", "--out", str(out),
          "--start", "1.5,1.0,0.5"])
    assert out.stat().st_size > 1000


@pytest.mark.parametrize("argv, needle", [
    (["show", "nowhere", "--out", "x.png"], "unknown world 'nowhere'"),
    (["show", "env1", "--out", "x.png", "--start", "0.0,0.0,0"], "inside an obstacle"),
    (["show", "env1", "--out", "x.png", "--start", "1,2"], "expected 3"),
])
def test_bad_input_prints_one_line_and_exits_2(tmp_path: Path, capsys, argv, needle) -> None:
    argv = [a if a != "x.png" else str(tmp_path / "x.png") for a in argv]
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("pulslam: error: ") and needle in err[0]
    assert not (tmp_path / "x.png").exists()


def test_image_levels_and_scale_bar(builtin_worlds) -> None:
    world = builtin_worlds["tb3_house"]
    img = world_image(world)
    assert set(np.unique(img)) == {0.0, 0.78, 1.0}
    assert np.array_equal(img == 1.0, world.free_mask)
    assert [scale_bar_length(w) for w in (15.24, 3.0, 19.2, 120.0)] == [2.0, 0.5, 2.0, 20.0]

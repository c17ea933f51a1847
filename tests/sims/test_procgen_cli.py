"""``pulslam worlds generate`` and ``pulslam show generated:…``; world sources; file export."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pulslam.cli import main
from pulslam.errors import InvalidArgumentError, UnknownNameError
from pulslam.sims import load_world
from pulslam.sims.procgen import SPLITS, generate, world_source
from pulslam.sims.procgen.export import blocked_rectangles, save_world


@pytest.mark.parametrize("fmt", ["yaml", "ros"])
def test_generate_writes_files_that_load_back_to_the_same_world(tmp_path: Path, capsys,
                                                               fmt: str) -> None:
    main(["worlds", "generate", "--family", "clutter", "--n", "2", "--seed", "7", "--out",
          str(tmp_path), "--format", fmt])
    assert capsys.readouterr().out.count("loads back identical") == 2
    for seed in (7, 8):
        world = generate("clutter", seed)
        back = load_world(str(tmp_path / f"clutter_{seed}.yaml"))
        assert np.array_equal(back.occupancy, world.occupancy)
        assert np.array_equal(back.origin, world.origin)
        assert abs(back.free_area - world.free_area) <= 0.01 * world.free_area
        assert back.name == world.name and back.t_max == world.t_max
        assert np.allclose(back.start_poses, world.start_poses)
    assert (tmp_path / "clutter_7.pgm").exists() == (fmt == "ros")


def test_generate_takes_parameters_and_splits(tmp_path: Path) -> None:
    main(["worlds", "generate", "--family", "house", "--n", "1", "--split", "test", "--out",
          str(tmp_path), "--param", "area=50,70", "--param", "rooms=3"])
    back = load_world(str(tmp_path / "house_1000000.yaml"))
    assert 50 <= back.free_area <= 70
    assert back.name == "generated:house/1000000"


@pytest.mark.parametrize("argv, needle", [
    (["--family", "castle"], "unknown world family 'castle'"),
    (["--family", "rooms", "--seed", "999999", "--n", "2"], "leave the train split"),
    (["--family", "rooms", "--split", "test", "--seed", "5"], "leave the test split"),
    (["--family", "rooms", "--split", "dev"], "unknown split 'dev'"),
    (["--family", "rooms", "--n", "0"], "--n 0"),
    (["--family", "rooms", "--format", "png"], "--format 'png'"),
    (["--family", "rooms", "--param", "area"], "--param 'area'"),
    (["--family", "rooms", "--param", "area=90,40"], "area=(90, 40): inverted range"),
    (["--family", "rooms", "--param", "rooms=40", "--param", "area=30"], "rooms=40"),
    (["--family", "house", "--param", "door_width=0.2"], "door_width=0.2"),
])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path: Path, capsys, argv,
                                                         needle) -> None:
    out = tmp_path / "worlds"
    with pytest.raises(SystemExit) as info:
        main(["worlds", "generate", *argv, "--out", str(out)])
    assert info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("pulslam: error: ") and needle in err[0]
    assert not out.exists()


def test_generate_refuses_to_overwrite_without_force(tmp_path: Path, capsys) -> None:
    args = ["worlds", "generate", "--family", "rooms", "--n", "1", "--out", str(tmp_path)]
    main(args)
    before = (tmp_path / "rooms_0.yaml").read_bytes()
    with pytest.raises(SystemExit):
        main(args)
    assert "--force" in capsys.readouterr().err
    main([*args, "--force"])
    assert (tmp_path / "rooms_0.yaml").read_bytes() == before


def test_show_draws_a_generated_world(tmp_path: Path, capsys) -> None:
    main(["show", "generated:corridors/17", "--out", str(tmp_path / "c.png")])
    assert (tmp_path / "c.png").stat().st_size > 1000
    assert f"free area {generate('corridors', 17).free_area:.1f}" in capsys.readouterr().out
    with pytest.raises(SystemExit) as info:
        main(["show", "generated:corridors", "--out", str(tmp_path / "d.png")])
    assert info.value.code == 2 and not (tmp_path / "d.png").exists()


def test_contact_sheet(tmp_path: Path, capsys) -> None:
    from PIL import Image

    main(["worlds", "sheet", "--family", "house", "--n", "4", "--columns", "2", "--out",
          str(tmp_path / "s.png")])
    with Image.open(tmp_path / "s.png") as im:
        assert im.size[0] > 500 and abs(im.size[0] - im.size[1]) < 0.2 * im.size[0]
    assert "4 house worlds" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["worlds", "sheet", "--family", "house", "--split", "test", "--n", "30",
              "--out", str(tmp_path / "t.png")])
    assert "not in the test split" in capsys.readouterr().err


def test_blocked_rectangles_cover_exactly_the_blocked_cells() -> None:
    rng = np.random.default_rng(0)
    occ = rng.random((30, 40)) < 0.3
    occ[5:15, 10:30] = True
    cover = np.zeros_like(occ, dtype=np.int32)
    for r0, c0, r1, c1 in blocked_rectangles(occ):
        cover[r0:r1, c0:c1] += 1
    assert np.array_equal(cover, occ.astype(np.int32))  # all blocked cells, each once
    with pytest.raises(InvalidArgumentError, match="format 'svg'"):
        save_world(generate("rooms", 1), "/nonexistent/x", "svg")


# ----------------------------------------------------------------------------- sources
def test_single_world_sources() -> None:
    one = world_source("generated:rooms/17")
    assert not one.is_distribution and one.name == "generated:rooms/17"
    w = one.sample(np.random.default_rng(0))
    assert np.array_equal(w.occupancy, generate("rooms", 17).occupancy)
    assert one.worlds()[0] is w
    assert world_source("env2").worlds()[0].name == "env2"
    assert world_source(w).sample(np.random.default_rng(1)) is w


def test_test_split_is_a_fixed_set_of_twenty_worlds() -> None:
    source = world_source("generated:house:test")
    assert source.is_distribution  # samples differ, from a fixed list
    names = [n.rsplit("/", 1)[1] for n in source.names]
    assert [int(s) for s in names] == list(SPLITS["test"])
    drawn = {source.sample(np.random.default_rng(k)).name for k in range(12)}
    assert len(drawn) > 3 and all(n in source.names for n in drawn)


def test_distribution_draws_new_train_worlds_reproducibly() -> None:
    source = world_source("generated:rooms+corridors")
    assert source.is_distribution

    def names(seed: int) -> list[str]:
        rng = np.random.default_rng(seed)
        return [source.draw(rng)[0] + f"/{source.draw(rng)[1]}" for _ in range(20)]

    assert names(3) == names(3) and names(3) != names(4)
    draws = [source.draw(np.random.default_rng(k)) for k in range(40)]
    assert {f for f, _ in draws} == {"rooms", "corridors"}
    assert all(s in SPLITS["train"] for _, s in draws)
    w = source.sample(np.random.default_rng(5))
    assert source.sample(np.random.default_rng(5)) is w  # cached
    with pytest.raises(InvalidArgumentError, match=r"no fixed list.*:test"):
        source.worlds()
    assert set(world_source("generated:all").families) == {"rooms", "corridors", "clutter",
                                                          "house"}


@pytest.mark.parametrize("spec, error, needle", [
    ("generated:castle", UnknownNameError, "unknown world family 'castle'"),
    ("generated:rooms:dev", InvalidArgumentError, "unknown split 'dev'"),
    ("generated:rooms/x", InvalidArgumentError, "seed 'x'"),
    ("generated:rooms:test/17", InvalidArgumentError, "not in the test split"),
    ("generated:rooms+house/3", InvalidArgumentError, "one world of one family"),
    ("generated:rooms+rooms", InvalidArgumentError, "named twice"),
    ("generated:", InvalidArgumentError, "no family"),
])
def test_bad_source_names(spec: str, error: type, needle: str) -> None:
    with pytest.raises(error, match=needle):
        world_source(spec)


def test_source_parameters_are_checked_at_once() -> None:
    with pytest.raises(InvalidArgumentError, match="door_width"):
        world_source("generated:all", door_width=0.1)
    with pytest.raises(InvalidArgumentError, match="apply only to generated"):
        world_source("env1", area=(40, 60))
    small = world_source("generated:clutter", area=(40, 60))
    assert 40 <= small.sample(np.random.default_rng(0)).free_area <= 60


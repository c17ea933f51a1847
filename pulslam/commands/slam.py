"""``pulslam slam``: offline SLAM on a CARMEN log, a ROS bag, or a g2o pose graph."""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from pulslam.commands._common import output_folder, parse_floats
from pulslam.errors import InvalidArgumentError

if TYPE_CHECKING:
    from pulslam.slam.log_variants import LogVariant


def slam(
    out: Annotated[Path, typer.Option("--out", help="output folder")],
    log: Annotated[Path | None, typer.Option("--log", help="CARMEN log (.log or .gz)")] = None,
    bag: Annotated[Path | None, typer.Option("--bag", help="ROS 1 .bag or ROS 2 bag")] = None,
    g2o: Annotated[Path | None, typer.Option("--g2o", help="g2o SE2 pose graph")] = None,
    backend: Annotated[str, typer.Option(help="SLAM backend for --log / --bag")] = "gtsam",
    config: Annotated[Path | None, typer.Option(help="YAML config file")] = None,
    set_: Annotated[
        list[str] | None, typer.Option("--set", help="config override key=value")
    ] = None,
    odom_noise: Annotated[
        str,
        typer.Option(
            help="--log drift per increment: trans_frac,trans_abs_m,rot_frac,rot_abs_deg"
        ),
    ] = "0.05,0.01,0.05,0.5",
    seed: Annotated[int, typer.Option(help="seed of the simulated odometry drift")] = 0,
    laser_fov: Annotated[
        float, typer.Option(help="--log: degrees the FLASER beams cover, first at -fov/2")
    ] = 180.0,
    beam_step: Annotated[
        float | None,
        typer.Option(help="--log: degrees between beams (default: the log's "
                     "laser_front_laser_resolution, else fov/n, fov/(n-1) for odd n)"),
    ] = None,
    every: Annotated[
        int, typer.Option(help="--log: use every k-th scan only (a log recorded at a lower "
                          "rate)")
    ] = 1,
    max_range: Annotated[
        float | None, typer.Option(help="--log: returns beyond this many metres become "
                                   "no-returns (a shorter-range laser)")
    ] = None,
    crop_fov: Annotated[
        float | None, typer.Option(help="--log: keep only the beams within ±crop_fov/2 degrees "
                                   "of the heading (a narrower laser)")
    ] = None,
    scan_consistency: Annotated[
        bool, typer.Option("--scan-consistency", help="--log: also check how well consecutive "
                           "keyframe scans line up, placed by the estimate and by the reference")
    ] = False,
    scan_topic: Annotated[str, typer.Option(help="--bag LaserScan topic")] = "/scan",
    odom_topic: Annotated[str, typer.Option(help="--bag Odometry topic")] = "/odom",
    max_dt: Annotated[
        float, typer.Option(help="--bag: largest scan/odometry time gap accepted, s")
    ] = 0.1,
    method: Annotated[str, typer.Option(help="--g2o optimiser: lm | isam2")] = "lm",
    robust: Annotated[
        str | None, typer.Option(help="--g2o robust kernel: huber | cauchy (default none)")
    ] = None,
    ignore_unknown: Annotated[
        bool, typer.Option("--ignore-unknown", help="--g2o: skip unknown line types")
    ] = False,
    force: Annotated[bool, typer.Option("--force", help="overwrite earlier results")] = False,
) -> None:
    """Run SLAM offline on recorded data and write trajectory, map, graph and summary."""
    from pulslam.config import load_config

    sources = [s for s in (log, bag, g2o) if s is not None]
    if len(sources) != 1:
        raise InvalidArgumentError("give exactly one of --log, --bag, --g2o")
    # Parse everything that can be refused before the output folder exists.
    trans_frac, trans_abs, rot_frac, rot_abs = parse_floats(odom_noise, 4, "--odom-noise")
    noise = (trans_frac, trans_abs, rot_frac, rot_abs)
    cfg = load_config(config, tuple(set_ or ()))
    if not 0.0 < laser_fov <= 360.0:
        raise InvalidArgumentError(f"--laser-fov {laser_fov:g}: expected degrees in (0, 360]")
    if beam_step is not None and not 0.0 < beam_step <= 10.0:
        raise InvalidArgumentError(f"--beam-step {beam_step:g}: expected degrees in (0, 10]")
    geometry = (math.radians(laser_fov), None if beam_step is None else math.radians(beam_step))
    variant = _variant(every, max_range, crop_fov)
    with output_folder(out, "summary.json", force) as out_dir:
        if g2o is not None:
            summary = _optimise_g2o(g2o, out_dir, method, robust, ignore_unknown)
        elif log is not None:
            summary = _run_log(log, out_dir, backend, cfg, seed, noise, geometry, variant,
                               scan_consistency)
        else:
            from pulslam.interop.rosbag import run_bag_slam

            summary = run_bag_slam(
                Path(str(bag)), out_dir, backend=backend, config=cfg, scan_topic=scan_topic,
                odom_topic=odom_topic, max_dt=max_dt,
            )
    _print_summary(summary, out_dir)


def _variant(every: int, max_range: float | None, crop_fov: float | None) -> LogVariant:
    """The thinning ``--every / --max-range / --crop-fov`` ask for (refused if invalid)."""
    if every < 1:
        raise InvalidArgumentError(f"--every {every}: expected an integer ≥ 1")
    if max_range is not None and not (math.isfinite(max_range) and max_range > 0):
        raise InvalidArgumentError(f"--max-range {max_range:g}: expected metres > 0")
    if crop_fov is not None and not 0.0 < crop_fov <= 360.0:
        raise InvalidArgumentError(f"--crop-fov {crop_fov:g}: expected degrees in (0, 360]")
    from pulslam.slam.log_variants import LogVariant

    return LogVariant(every=every, max_range=max_range,
                      fov=None if crop_fov is None else math.radians(crop_fov))


def _run_log(
    log: Path, out_dir: Path, backend: str, cfg: Any, seed: int,
    noise: tuple[float, float, float, float], geometry: tuple[float, float | None],
    variant: LogVariant, scan_consistency: bool,
) -> dict[str, Any]:
    """``--log``: offline SLAM; a stamp warning becomes one stderr line."""
    from pulslam.interop.carmen_log import run_carmen_log
    from pulslam.slam.stamps import StampWarning

    with _warnings_to_stderr(StampWarning):
        return run_carmen_log(log, out_dir, backend=backend, config=cfg, seed=seed,
                              odom_noise=noise, fov=geometry[0], beam_step=geometry[1],
                              variant=variant, scan_consistency=scan_consistency)


def _optimise_g2o(
    g2o: Path, out_dir: Path, method: str, robust: str | None, ignore_unknown: bool
) -> dict[str, Any]:
    """``--g2o``: optimise the graph; skipped-line warnings become one stderr line each."""
    from pulslam.interop.g2o import G2oWarning, optimize_g2o_file

    with _warnings_to_stderr(G2oWarning):
        return optimize_g2o_file(
            g2o, out_dir, method=method, robust=robust, ignore_unknown=ignore_unknown
        )


@contextmanager
def _warnings_to_stderr(category: type[Warning]) -> Iterator[None]:
    """Inside: each ``category`` warning becomes one ``pulslam: warning: …`` stderr line.

    Other warnings are re-issued unchanged when the block ends.
    """
    import sys
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", category)
        yield
    for warning in caught:
        if issubclass(warning.category, category):
            print(f"pulslam: warning: {warning.message}", file=sys.stderr)
        else:
            warnings.warn_explicit(warning.message, warning.category, warning.filename,
                                   warning.lineno)


def _print_summary(summary: dict[str, Any], out_dir: Path) -> None:
    table = Table(title=f"pulslam slam → {out_dir}")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    for key, value in summary.items():
        if isinstance(value, float):
            table.add_row(key, f"{value:.6g}")
        elif isinstance(value, int | str | bool):
            table.add_row(key, str(value))
    Console().print(table)


def register(app: typer.Typer) -> None:
    """Add ``pulslam slam`` to ``app``."""
    app.command("slam")(slam)

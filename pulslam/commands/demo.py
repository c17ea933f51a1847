"""``pulslam demo``: the README's main job on embedded defaults.

The shipped PUL-SLAM policy, frontier and RRT on env2 and the real TurtleBot3 house map,
one trial each, GTSAM SLAM; the table is printed and everything is written to
``./pulslam-demo/``. Running it again reuses the finished episodes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

DEMO_WORLDS = ("env2", "tb3_house")
DEMO_METHODS = ("pul", "frontier", "rrt")


def demo(
    out: Annotated[Path, typer.Option("--out", help="results folder")] = Path("pulslam-demo"),
    jobs: Annotated[int | None, typer.Option(help="parallel processes (default: cores)")] = None,
    max_time: Annotated[float, typer.Option("--max-time", help="time cap, simulated s")] = 600.0,
) -> None:
    """Run the shipped policy, frontier and RRT on env2 and tb3_house (one trial each)."""
    from pulslam.commands.evaluate import run_evaluation
    from pulslam.evaluate import default_jobs

    run_evaluation(
        DEMO_WORLDS, DEMO_METHODS, trials=1, seed=0, backend="gtsam",
        jobs=jobs if jobs is not None else default_jobs(), max_time=max_time, out=out,
        policy_paths={}, config=None, overrides=(),
    )


def register(app: typer.Typer) -> None:
    """Add ``pulslam demo`` to ``app``."""
    app.command("demo")(demo)

"""Per-family summary of an evaluation on procedural test worlds.

Reads the ``episodes.csv`` of one or more ``pulslam evaluate`` folders whose worlds are
``generated:<family>/<seed>`` names and prints, per family and method: worlds, mean and
minimum completeness, episodes with a collision, episodes that ended by themselves
(anything but the time cap), mean time and path. Writes the table as Markdown and JSON
beside the first folder (``generalisation.md`` / ``generalisation.json``). When several folders
hold the same world, method and trial, the first folder listed wins (newer runs first).

    python benchmarks/generalisation_table.py results/generalisation [more folders]
"""

from __future__ import annotations

import argparse
import csv
import json
from collections import defaultdict
from pathlib import Path

import numpy as np


def family_of(world: str) -> str:
    """``generated:rooms/1000003`` → ``rooms``; other names are their own family."""
    if world.startswith("generated:"):
        return world[len("generated:"):].split("/")[0].split(":")[0]
    return world


def summarise(rows: list[dict[str, str]]) -> list[dict[str, object]]:
    """One summary row per (family, method), in first-seen order."""
    groups: dict[tuple[str, str], list[dict[str, str]]] = defaultdict(list)
    for row in rows:
        groups[(family_of(row["world"]), row["method"])].append(row)
    out = []
    for (family, method), g in groups.items():
        comp = np.array([float(r["completeness"]) for r in g])
        time_s = np.array([float(r["time_s"]) for r in g])
        path = np.array([float(r["path_m"]) for r in g])
        out.append({
            "family": family, "method": method, "episodes": len(g),
            "mean_completeness": float(comp.mean()), "min_completeness": float(comp.min()),
            "collisions": sum(int(float(r["collisions"])) > 0 for r in g),
            "ended_by_itself": sum(r["termination_reason"] != "timeout" for r in g),
            "mean_time_s": float(time_s.mean()), "mean_path_m": float(path.mean()),
            "reasons": dict(sorted({k: sum(r["termination_reason"] == k for r in g)
                                    for k in {r["termination_reason"] for r in g}}.items())),
        })
    return out


def markdown(summary: list[dict[str, object]]) -> str:
    """The summary as a Markdown table."""
    lines = ["| family | method | worlds | completeness mean (min) % | collisions | "
             "ended by itself | time s | path m | reasons |",
             "|---|---|---|---|---|---|---|---|---|"]
    for s in summary:
        reasons = ", ".join(f"{k} {v}" for k, v in s["reasons"].items())  # type: ignore[union-attr]
        lines.append(
            f"| {s['family']} | {s['method']} | {s['episodes']} | "
            f"{100 * float(s['mean_completeness']):.1f} ({100 * float(s['min_completeness']):.1f})"
            f" | {s['collisions']} | {s['ended_by_itself']} | {float(s['mean_time_s']):.0f} | "
            f"{float(s['mean_path_m']):.0f} | {reasons} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+", type=Path)
    args = parser.parse_args()
    rows: list[dict[str, str]] = []
    seen: set[tuple[str, str, str]] = set()
    for folder in args.folders:  # an episode in an earlier folder wins over a later one's
        with open(folder / "episodes.csv", newline="", encoding="utf-8") as fh:
            for row in csv.DictReader(fh):
                key = (row["world"], row["method"], row.get("trial", ""))
                if key not in seen:
                    seen.add(key)
                    rows.append(row)
    summary = summarise(rows)
    text = markdown(summary)
    print(text)
    (args.folders[0] / "generalisation.md").write_text(text, encoding="utf-8")
    (args.folders[0] / "generalisation.json").write_text(json.dumps(summary, indent=2) + "\n",
                                                         encoding="utf-8")


if __name__ == "__main__":
    main()

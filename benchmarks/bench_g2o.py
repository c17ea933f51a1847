"""Benchmark: ``pulslam slam --g2o`` on a generated Manhattan-world pose graph.

Generates the graph (seeded), writes it as g2o, and runs :func:`optimize_g2o_file` — the
function behind ``pulslam slam --g2o`` — with Levenberg–Marquardt and iSAM2, with and
without outlier loop closures (Cauchy kernel). Prints a table and writes
``benchmarks/results/bench_g2o.json``. Usage::

    python benchmarks/bench_g2o.py [--poses 3500] [--seed 0] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

from pulslam.atomic import write_json
from pulslam.interop.g2o import optimize_g2o_file, read_g2o, write_g2o
from pulslam.interop.manhattan import absolute_trajectory_error, generate_manhattan


def run(n_poses: int, seed: int, work: Path) -> list[dict[str, object]]:
    """Run every case and return one row per (graph, method, kernel)."""
    rows: list[dict[str, object]] = []
    cases = [("manhattan", 0.0, None), ("manhattan+10%outliers", 0.1, None),
             ("manhattan+10%outliers", 0.1, "cauchy")]
    for name, outliers, robust in cases:
        ds = generate_manhattan(n_poses, seed, outlier_fraction=outliers)
        src = write_g2o(work / f"{name}.g2o", ds.graph)
        for method in ("lm", "isam2"):
            out = work / f"{name}-{method}-{robust or 'none'}"
            s = optimize_g2o_file(src, out, method=method, robust=robust, ignore_unknown=False)
            final = read_g2o(out / "optimized.g2o").poses
            rows.append({
                "graph": name, "method": method, "robust": robust or "none",
                "poses": s["vertices"], "edges": s["edges"],
                "loop_closures": s["loop_closures"], "outliers": int(ds.outliers.size),
                "initial_chi2": s["initial_chi2"], "final_chi2": s["final_chi2"],
                "final_chi2_g2o": s["final_chi2_g2o"],
                "dof": 3 * (s["edges"] - s["vertices"] + 1),
                "iterations": s["iterations"], "time_s": s["time_s"],
                "ate_initial_m": absolute_trajectory_error(ds.graph.poses, ds.truth),
                "ate_final_m": absolute_trajectory_error(final, ds.truth),
            })
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=3500)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        rows = run(args.poses, args.seed, Path(tmp))
    header = ("graph", "method", "robust", "poses", "edges", "initial_chi2", "final_chi2",
              "dof", "iterations", "time_s", "ate_initial_m", "ate_final_m")
    print(" | ".join(header))
    for r in rows:
        cells = []
        for h in header:
            v = r[h]
            cells.append(f"{v:.6g}" if isinstance(v, float) else str(v))
        print(" | ".join(cells))
    write_json(args.out / "bench_g2o.json", {"poses": args.poses, "seed": args.seed,
                                             "rows": rows})
    print(json.dumps({"written": str(args.out / "bench_g2o.json")}))


if __name__ == "__main__":
    main()

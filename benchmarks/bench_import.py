"""CPU cost of ``import pulslam`` beyond gymnasium's own import (fresh interpreters).

    python benchmarks/bench_import.py [--repeats 7]

Prints the median CPU seconds of ``import gymnasium``, of ``import pulslam`` after it, and of
``import pulslam.config``, each in a new process (the bar: pulslam ≤ 0.3 s beyond gymnasium).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys

PROBE = """
import time
t = time.process_time(); import gymnasium; gym_s = time.process_time() - t
t = time.process_time(); import {module}; own_s = time.process_time() - t
print(gym_s, own_s)
"""


def measure(module: str, repeats: int) -> tuple[float, float]:
    """Median (gymnasium CPU s, module CPU s after gymnasium) over ``repeats`` processes."""
    gym_s, own_s = [], []
    for _ in range(repeats):
        out = subprocess.run([sys.executable, "-c", PROBE.format(module=module)],
                             check=True, capture_output=True, text=True)
        g, o = (float(x) for x in out.stdout.split())
        gym_s.append(g)
        own_s.append(o)
    return statistics.median(gym_s), statistics.median(own_s)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    rows = {}
    for module in ("pulslam", "pulslam.config"):
        gym_s, own_s = measure(module, args.repeats)
        rows[module] = {"gymnasium_cpu_s": gym_s, "beyond_gymnasium_cpu_s": own_s}
        print(f"{module:16s} gymnasium {gym_s:.3f} s   beyond it {own_s:.3f} s CPU (median)")
    print(json.dumps(rows))


if __name__ == "__main__":
    main()

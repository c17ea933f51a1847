"""The bundled logs the SLAM tests read, and short pieces of them."""

from __future__ import annotations

import gzip
from pathlib import Path

INTEL = Path(__file__).resolve().parents[2] / "pulslam" / "data" / "intel-corrected.log.gz"


def intel_head(scans: int) -> list[str]:
    """The Intel log's lines up to (not including) its ``scans + 1``-th ``FLASER`` line."""
    lines, seen = [], 0
    with gzip.open(INTEL, "rt") as handle:
        for line in handle:
            if line.startswith("FLASER"):
                seen += 1
                if seen > scans:
                    break
            lines.append(line)
    return lines

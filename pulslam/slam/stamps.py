"""Time stamps of recorded scans: detect degenerate ones and write strictly increasing ones.

Several public CARMEN logs carry stamps that cannot order their scans: all equal, all zero,
printed with six significant digits (``1.13486e+09``), decreasing, or wrapping at 2³² s.
Trajectory tools (``evo``, the TUM scripts) pair poses by stamp and refuse or mis-pair such
files. The scans themselves are in recording order (the file order), which is what the
offline runner pairs with the reference, so the stamps are only metadata.

**Rule.** If every stamp is finite and strictly greater than the one before, the log's
stamps are kept. Otherwise all of them are synthesised from the scan order:
``t_k = t_0 + k · period``, with ``t_0`` the first stamp and ``period`` the median of
``|t_k − t_{k−1}|`` over consecutive scans (robust to a few wraps or jumps), or
:data:`FALLBACK_PERIOD` when that median is 0 (all equal, or too few digits). The
original stamps are kept beside the output (``stamps.csv``) and one warning says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pulslam.errors import InvalidArgumentError
from pulslam.types import FloatArray

FALLBACK_PERIOD = 1.0
"""Scan period used when the stamps carry none (all consecutive differences zero), s."""


class StampWarning(UserWarning):
    """The log's time stamps were replaced by synthesised, strictly increasing ones."""


@dataclass(frozen=True)
class StampCheck:
    """What was found in a sequence of stamps and what is written instead.

    Attributes:
        stamps: ``(K,)`` strictly increasing stamps to write, s.
        original: ``(K,)`` the stamps as recorded, s.
        synthesised: whether ``stamps`` were synthesised (else they equal ``original``).
        non_increasing: number of stamps not greater than their predecessor.
        period: the period used to synthesise, s (``nan`` when not synthesised).
    """

    stamps: FloatArray
    original: FloatArray
    synthesised: bool
    non_increasing: int
    period: float

    def describe(self, source: str) -> str:
        """One line for a user: what was wrong in ``source`` and what is written instead."""
        n = len(self.original)
        return (f"{source}: {self.non_increasing} of {max(n - 1, 0)} scan time stamps do not "
                f"increase; writing stamps t0 + k·{self.period:.6g} s in scan order "
                "(original stamps kept in stamps.csv)")


def check_stamps(stamps: FloatArray) -> StampCheck:
    """Apply the module's rule to ``stamps`` ``(K,)`` seconds, in scan order.

    Raises:
        InvalidArgumentError: ``stamps`` is not one-dimensional.
    """
    t = np.asarray(stamps, dtype=np.float64)
    if t.ndim != 1:
        raise InvalidArgumentError(f"stamps must be a (K,) array, got shape {t.shape}")
    diffs = np.diff(t)
    bad = int(np.count_nonzero(~(diffs > 0)))  # NaN differences count as not increasing
    if np.all(np.isfinite(t)) and bad == 0:
        return StampCheck(t.copy(), t.copy(), False, 0, float("nan"))
    finite = np.abs(diffs[np.isfinite(diffs)])
    period = float(np.median(finite)) if finite.size else 0.0
    if not (period > 0 and math.isfinite(period)):
        period = FALLBACK_PERIOD
    t0 = float(t[0]) if t.size and math.isfinite(t[0]) else 0.0
    out = t0 + period * np.arange(t.size, dtype=np.float64)
    return StampCheck(out, t.copy(), True, bad, period)


def format_stamps_csv(check: StampCheck) -> str:
    """``scan,log_stamp,written_stamp`` rows (17 significant digits) for ``stamps.csv``."""
    lines = ["scan,log_stamp,written_stamp"]
    for k, (a, b) in enumerate(zip(check.original, check.stamps, strict=True)):
        lines.append(f"{k},{float(a):.17g},{float(b):.17g}")
    return "\n".join(lines) + "\n"

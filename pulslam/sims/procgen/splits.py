"""Seed splits of the generated worlds: train, validation and test never overlap.

The same seed ranges hold for every family (a seed names a different world in each):

========== ====================== =========================================
split      seeds                  use
========== ====================== =========================================
train      0 … 999,999            training distributions (``generated:rooms``)
test       1,000,000 … 1,000,019  the fixed test set (``generated:rooms:test``)
validation 1,000,020 … 1,000,039  model selection (``generated:rooms:validation``)
========== ====================== =========================================
"""

from __future__ import annotations

import numbers

from pulslam.errors import InvalidArgumentError

SPLITS: dict[str, range] = {
    "train": range(0, 1_000_000),
    "test": range(1_000_000, 1_000_020),
    "validation": range(1_000_020, 1_000_040),
}
"""Seeds of each split, shared by all families."""

SEED_LIMIT = SPLITS["validation"].stop
"""Seeds run from 0 up to (not including) this number."""


def _describe() -> str:
    return ", ".join(f"{name} {r.start}–{r.stop - 1}" for name, r in SPLITS.items())


def check_split(split: str) -> range:
    """The seeds of ``split``, or :class:`InvalidArgumentError` naming the valid splits."""
    if split not in SPLITS:
        raise InvalidArgumentError(f"unknown split {split!r}; splits: {', '.join(SPLITS)}")
    return SPLITS[split]


def check_seed(seed: object, split: str | None = None) -> int:
    """``seed`` as an ``int`` if it lies in ``split`` (or in any split when ``None``)."""
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise InvalidArgumentError(f"seed {seed!r}: expected a whole number in one of the "
                                   f"splits ({_describe()})")
    value = int(seed)
    if split is None:
        if not 0 <= value < SEED_LIMIT:
            raise InvalidArgumentError(f"seed {value} lies outside every split; valid seeds: "
                                       f"{_describe()}")
        return value
    seeds = check_split(split)
    if value not in seeds:
        raise InvalidArgumentError(f"seed {value} is not in the {split} split "
                                   f"({seeds.start}–{seeds.stop - 1})")
    return value


def split_of(seed: int) -> str:
    """The split holding ``seed``."""
    for name, seeds in SPLITS.items():
        if seed in seeds:
            return name
    raise InvalidArgumentError(f"seed {seed} lies outside every split; valid seeds: "
                               f"{_describe()}")

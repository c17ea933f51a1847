"""Evaluation harness (kept for imports): see :mod:`pulslam.evaluation`."""

from __future__ import annotations

from pulslam.evaluation import *  # noqa: F403
from pulslam.evaluation import __all__ as __all__

"""The DDS tests' domain reservation (``conftest.reserved_domain``): no ROS needed."""

from __future__ import annotations

import pytest
from conftest import reserved_domain

# lock names only: ids outside ROS's range, so no DDS test running now holds them
IDS = range(1000, 1002)


def test_domains_held_at_once_differ_and_running_out_is_an_error():
    with reserved_domain(IDS) as a, reserved_domain(IDS) as b:
        assert {a, b} == set(IDS)
        with pytest.raises(RuntimeError, match="reserved"), reserved_domain(IDS):
            pass
    # released at the end of the block: both can be had again
    with reserved_domain(IDS) as a, reserved_domain(IDS) as b:
        assert {a, b} == set(IDS)

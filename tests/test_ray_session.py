"""``pulslam.ray_session``: the install hint, and a session shuts down only what it started."""

from __future__ import annotations

import sys

import pytest

from pulslam.errors import InvalidArgumentError
from pulslam.ray_session import import_ray, ray_session


def test_missing_ray_says_which_extra_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # makes `import ray` raise ImportError
    with pytest.raises(InvalidArgumentError, match=r"pip install 'pulslam\[ray\]'"):
        import_ray()
    with pytest.raises(InvalidArgumentError, match="optional extra"), ray_session(None, 1, False):
        pass


@pytest.mark.slow  # Ray's start takes a minute on a loaded 2-core machine
@pytest.mark.ray
def test_session_starts_and_stops_a_local_instance_but_leaves_an_existing_one() -> None:
    ray = pytest.importorskip("ray", reason="optional extra: pip install 'pulslam[ray]'")
    assert not ray.is_initialized()
    with ray_session(None, local_cpus=1, cluster_logs=False) as session:
        assert session is ray and ray.is_initialized()
        assert ray.cluster_resources()["CPU"] == 1.0
    assert not ray.is_initialized()
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    try:
        with ray_session("ray://nowhere:1", local_cpus=2, cluster_logs=True):
            assert ray.cluster_resources()["CPU"] == 1.0  # the existing instance, not a new one
        assert ray.is_initialized()
    finally:
        ray.shutdown()

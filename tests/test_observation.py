"""The lidar observation ŝ_t: normalisation and beam sampling."""

from __future__ import annotations

import numpy as np
import pytest

from pulslam.errors import InvalidArgumentError
from pulslam.observation import normalise_scan, sample_beams, sector_starts


def test_normalise_inf_nan_and_clip() -> None:
    # inf = no return → 1; nan = invalid (the simulator's "closer than range_min") → 0
    r = np.array([0.0, 1.75, 3.5, 7.0, np.inf, np.nan, -np.inf, -1.0])
    assert normalise_scan(r, 3.5).tolist() == [0.0, 0.5, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0]


def test_uniform_takes_every_15th_of_360() -> None:
    r = np.arange(360, dtype=np.float64) / 100.0  # beam i reads i cm
    s = sample_beams(r, 24, "uniform", range_max=3.5)
    assert s.shape == (24,)
    np.testing.assert_allclose(s, np.minimum(np.arange(0, 360, 15) / 100.0 / 3.5, 1.0))


def test_min_takes_sector_minimum() -> None:
    r = np.full(360, 3.0)
    r[20] = 0.35  # sector 1 holds beams 15..29
    r[359] = np.inf
    s = sample_beams(r, 24, "min", range_max=3.5)
    expected = np.full(24, 3.0 / 3.5)
    expected[1] = 0.1
    np.testing.assert_allclose(s, expected)
    assert sample_beams(r, 24, "uniform", range_max=3.5)[1] == pytest.approx(3.0 / 3.5)


def test_sector_boundaries_uneven() -> None:
    assert sector_starts(10, 3).tolist() == [0, 3, 6, 10]
    assert sample_beams(np.arange(10.0), 3, "min", range_max=10.0).tolist() == [0.0, 0.3, 0.6]


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [(dict(n_beams=0), "n_beams"), (dict(n_beams=361), "n_beams"),
     (dict(sampling="max"), "beam_sampling"), (dict(range_max=0.0), "range_max")],
)
def test_bad_arguments(kwargs: dict[str, object], name: str) -> None:
    with pytest.raises(InvalidArgumentError, match=name):
        sample_beams(np.ones(360), **kwargs)  # type: ignore[arg-type]


@pytest.mark.parametrize("sampling", ["uniform", "min"])
def test_beam_sampler_equals_sample_beams(sampling: str) -> None:
    from pulslam.observation import BeamSampler

    r = np.random.default_rng(0).uniform(0.0, 5.0, 360)
    r[::7] = np.inf
    r[3] = np.nan
    sampler = BeamSampler(360, 24, sampling, 3.5)
    np.testing.assert_array_equal(sampler(r), sample_beams(r, 24, sampling, 3.5))
    with pytest.raises(InvalidArgumentError, match="shape"):
        sampler(np.ones(180))

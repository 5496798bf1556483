"""The latency histogram: percentiles of every sample, within 1% of numpy's, in constant memory."""

import numpy as np
import pytest

from kerberos.world.stats import Histogram


def test_percentiles_match_numpy_within_a_bin():
    rng = np.random.default_rng(4)
    values = np.concatenate([rng.lognormal(2.5, 0.4, 50_000), rng.uniform(40, 200, 500)])
    h = Histogram()
    for v in values:
        h.add(float(v))
    assert h.n == values.size
    for p in (50, 90, 99, 99.9):
        assert h.percentile(p) == pytest.approx(np.percentile(values, p), rel=0.012)


def test_empty_and_extremes():
    h = Histogram()
    assert h.percentile(50) == 0.0
    for v in (0.0, -3.0, 1e9):
        h.add(v)
    assert h.percentile(1) == pytest.approx(0.01) and h.percentile(100) == pytest.approx(1e5)

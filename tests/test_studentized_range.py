"""The vectorised studentized range distribution against SciPy's adaptive integration."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from fingernail.study import studentized_range as sr


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 30), st.floats(1.0, 1e4), st.lists(st.floats(0.0, 40.0), min_size=1, max_size=5))
def test_the_cdf_and_sf_equal_scipys(k, df, q):
    q = np.array(q)
    ref = stats.studentized_range.cdf(q, k, df)
    np.testing.assert_allclose(sr.cdf(q, k, df), ref, atol=1e-8, rtol=0)
    np.testing.assert_allclose(sr.sf(q, k, df), 1 - ref, atol=1e-8, rtol=0)


@pytest.mark.parametrize(("k", "df"), [(2, 1), (3, 7), (5, 12.5), (8, 100), (30, 3), (4, 1e7)])
def test_the_critical_value_equals_scipys_and_tabulated_ones(k, df):
    assert sr.ppf(0.95, k, df) == pytest.approx(stats.studentized_range.ppf(0.95, k, df), rel=1e-8)


def test_known_values_and_limits():
    # tabulated q(0.95; k, ν) (Harter 1960): k = 3, ν = 10 → 3.877; k = 5, ν = 20 → 4.232
    assert sr.ppf(0.95, 3, 10) == pytest.approx(3.877, abs=5e-4)
    assert sr.ppf(0.95, 5, 20) == pytest.approx(4.232, abs=5e-4)
    # two groups: Q = √2 |t|, so P(Q > q) is the two-sided t p-value at q / √2
    assert sr.sf(3.0, 2, 9) == pytest.approx(2 * stats.t.sf(3.0 / np.sqrt(2), 9), abs=1e-9)
    # infinite degrees of freedom: the range of normals itself
    assert sr.cdf(3.314, 3, 1e7) == pytest.approx(0.95, abs=1e-4)
    assert sr.cdf(0.0, 4, 10) == 0.0
    # the tail of a few degrees of freedom is heavy (a power of q), not zero
    far = sr.sf(np.array([20.0, 40.0, 60.0]), 4, 10)
    assert (np.diff(far) < 0).all() and (far > 0).all()
    with pytest.raises(ValueError, match="k ≥ 2"):
        sr.cdf(1.0, 1, 10)

"""Ties broken by rule (alloc._ties): what is chosen or sorted does not depend on the last bits of the values."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from alloc._ties import TIE_RTOL, tie_ranks, tied_with, tolerant_argmax, tolerant_argmin, tolerant_order

values = st.lists(st.sampled_from([-2.0, -1.0, 0.0, 0.5, 1.0, 3.0, np.inf, -np.inf]), min_size=1, max_size=30)


def _jitter(v: np.ndarray, seed: int) -> np.ndarray:
    """Each finite value moved by up to 64 ulp, as another BLAS or libm would round it."""
    rng = np.random.default_rng(seed)
    out = v.copy()
    finite = np.isfinite(out) & (out != 0)
    out[finite] *= 1.0 + rng.integers(-64, 65, finite.sum()) * np.finfo(float).eps
    return out


@settings(max_examples=200, deadline=None, derandomize=True)
@given(values, st.integers(0, 2**32 - 1))
def test_order_and_choices_survive_rounding_noise(vals, seed):
    v = np.array(vals)
    noisy = _jitter(v, seed)
    assert np.array_equal(tolerant_order(v), tolerant_order(noisy))
    assert tolerant_argmin(v) == tolerant_argmin(noisy) and tolerant_argmax(v) == tolerant_argmax(noisy)
    order = tolerant_order(v)
    assert sorted(order.tolist()) == list(range(v.size))
    assert all(a <= b for a, b in zip(v[order][:-1], v[order][1:]))  # still sorted
    for a, b in zip(order[:-1], order[1:]):  # tied neighbours keep their index order
        if v[a] == v[b]:
            assert a < b


def test_ties_pick_the_first_index_and_name_the_twins():
    v = np.array([3.0, 1.0 + 1e-15, 2.0, 1.0, 1.0 - 2e-16])
    assert tolerant_argmin(v) == 1 and tied_with(v, 1) == [3, 4]
    assert tolerant_argmax(-v) == 1
    assert tolerant_order(v).tolist() == [1, 3, 4, 2, 0]
    # differences beyond the tolerance still decide
    w = np.array([1.0 + 1e-9, 1.0])
    assert tolerant_argmin(w) == 1 and tied_with(w, 1) == []


def test_secondary_keys_decide_within_a_tie_and_ranks_group_from_the_smallest():
    primary = [1.0, 1.0 + 1e-14, 0.5]
    secondary = [2.0, 1.0, 9.0]
    assert tolerant_order(primary, secondary).tolist() == [2, 1, 0]
    assert tie_ranks([0.0, 1.0, 1.0 + 0.5 * TIE_RTOL, np.nan, -np.inf, np.inf]).tolist() == [1, 2, 2, 4, 0, 3]
    with pytest.raises(ValueError, match="same length"):
        tolerant_order([1.0, 2.0], [1.0])

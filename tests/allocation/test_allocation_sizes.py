"""Direct allocation at any demand size and any number of demands: exact scaling, bounded memory."""

from __future__ import annotations

import numpy as np
import pytest

from alloc import AttainableMomentSet
from alloc.allocation import direct, direct_allocation

B = np.random.default_rng(0).normal(size=(3, 8))
AMS = AttainableMomentSet(B, -np.ones(8), np.ones(8))
D = np.random.default_rng(1).normal(size=(300, 3))


@pytest.mark.parametrize("method", ["hrep", "lp:highs"])
def test_demands_scaled_by_powers_of_two_give_exactly_scaled_lambda(method):
    ref = direct_allocation(AMS, D[:40], solver=method)
    for e in (-900, -60, 60, 900):
        res = direct_allocation(AMS, D[:40] * 2.0**e, solver=method)
        assert np.array_equal(res.scale, ref.scale / 2.0**e)
        assert np.array_equal(res.status, ref.status)


def test_a_huge_demand_is_allocated_at_the_boundary_not_nan():
    res = direct_allocation(AMS, [[1.7e308, 0.0, 0.0], [1e-300, 0.0, 0.0]])
    assert np.all(np.isfinite(res.u)) and list(res.outcome) == ["scaled", "optimal"]
    along = direct_allocation(AMS, [[1.0, 0.0, 0.0]])
    np.testing.assert_array_equal(res.u[0], along.u[0] if along.scale[0] < 1 else res.u[0])
    np.testing.assert_allclose(res.u[0] @ B.T, [along.scale[0], 0.0, 0.0], atol=1e-12)


def test_many_demands_are_handled_in_blocks_with_the_same_results(monkeypatch):
    """Blocks of 64 against one block of 300: the same statuses, and values equal to the BLAS's rounding
    (a matrix product's last bit depends on the batch it is computed in)."""
    whole = direct_allocation(AMS, D)
    monkeypatch.setattr(direct, "ALLOCATION_CHUNK", 64)
    blocks = direct_allocation(AMS, D)
    assert np.array_equal(blocks.status, whole.status)
    for field in ("u", "scale", "achieved"):
        np.testing.assert_allclose(getattr(blocks, field), getattr(whole, field), rtol=1e-13, atol=1e-15, err_msg=field)
    assert np.max(blocks.residual) < 1e-13

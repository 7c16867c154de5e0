"""An origin outside the set by rounding only (accepted, within 1e-9 of its size): LPs agree with hrep, never a wrong λ."""

from __future__ import annotations

import numpy as np
import pytest

from alloc import AttainableMomentSet, solve_rays

B = np.random.default_rng(0).normal(size=(3, 8))
LO, HI = -np.ones(8), np.ones(8)


def _outside_by(fraction: float) -> tuple[AttainableMomentSet, np.ndarray]:
    inside = AttainableMomentSet(B, LO, HI)
    n, b = inside.normals[0], inside.offsets[0]
    ams = AttainableMomentSet(B, LO, HI, origin=n * (b + fraction * inside.size))
    d = np.vstack([n, -n, np.random.default_rng(1).normal(size=(30, 3))])
    return ams, d


@pytest.mark.parametrize("method", ["lp:highs", "scipy", "cvxpy:HIGHS", "lp:clarabel", "cvxpy:CLARABEL"])
def test_lp_methods_agree_with_hrep_or_say_they_failed(method):
    ams, d = _outside_by(5e-10)
    ref = solve_rays(ams, d, method="hrep").scale
    res = solve_rays(ams, d, method=method)
    ok = res.status == "optimal"
    np.testing.assert_allclose(res.scale[ok], ref[ok], rtol=1e-9, atol=1e-12)
    assert ref[0] == 0.0 and ref[1] > 0  # leaving through the facet: 0; back into the set: the far side
    if "HIGHS" in method.upper() or method == "scipy":
        assert ok.all(), res.status  # the simplex methods answer every direction
        assert np.count_nonzero(res.scale == 0.0) == np.count_nonzero(ref == 0.0) > 1

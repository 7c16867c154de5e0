"""Sets too large for closed-form facets: refused before they exhaust memory, still solved by LP ("auto")."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_message
from numpy.testing import assert_allclose

from alloc import AttainableMomentSet, boundary_scale, solve_rays
from alloc.errors import InputError, OriginOutsideError, SetTooLargeError
from alloc.geometry.zonotope import FACET_MEMORY_LIMIT, facet_build_estimate, facet_memory_limit
from alloc.rays.solve import resolve_method


@pytest.mark.parametrize(("k", "m"), [(2, 5), (3, 8), (4, 10), (5, 9)])
def test_estimate_counts_the_facets_of_a_generic_set(k, m):
    """2 C(m, k-1) facets for generators in general position: the estimate is the count, not just a bound."""
    B = np.random.default_rng(k * 100 + m).normal(size=(k, m))
    ams = AttainableMomentSet(B, -np.ones(m), np.ones(m))
    n, peak = facet_build_estimate(k, m)
    assert ams.n_facets == n
    assert peak > 0 and ams.facets_available


def test_estimate_matches_measured_growth():
    """The estimate scales as C(m, r-1) x per-subset bytes: 8 x 30 about 3.6 GB (measured 4 GB), 8 x 40 about 37 GB."""
    assert facet_build_estimate(8, 30)[1] == pytest.approx(3.6e9, rel=0.05)
    assert facet_build_estimate(8, 40)[1] == pytest.approx(36.6e9, rel=0.05)
    assert facet_build_estimate(6, 24)[1] < 1e8


def test_a_set_past_the_limit_is_lp_only(monkeypatch):
    rng = np.random.default_rng(3)
    B = rng.normal(size=(4, 16))
    lo, hi = -np.ones(16), np.ones(16)
    full = AttainableMomentSet(B, lo, hi)
    d = rng.normal(size=(50, 4))
    exact = boundary_scale(full, d, method="hrep")
    monkeypatch.setenv("ALLOC_FACET_MEMORY_LIMIT", "1000")
    lean = AttainableMomentSet(B, lo, hi)
    assert not lean.facets_available and "not built" in repr(lean)
    with pytest.raises(SetTooLargeError, match=r"up to 1,120 facets \(2 C\(16, 3\)\), about .* GB to build, over the limit"):
        _ = lean.normals
    with pytest.raises(SetTooLargeError, match=r"in Python use an LP method \(method='lp:highs' or 'auto'\); alloc scale "
                       r"and alloc allocate take --method lp:highs; otherwise fewer effectors or channels"):
        boundary_scale(lean, d, method="hrep")
    assert resolve_method(lean, "auto") == "lp:highs" and resolve_method(full, "auto") == "hrep"
    res = solve_rays(lean, d)
    assert res.method == "lp:highs" and np.all(res.status == "optimal")
    assert_allclose(res.scale, exact, rtol=1e-9)
    with pytest.raises(OriginOutsideError, match=r"a linear program finds no u_min <= u <= u_max with B u = origin"):
        AttainableMomentSet(B, lo, hi, origin=1.001 * full.support(np.eye(4)[0])[0] * np.eye(4)[0])
    corner = B @ np.sign(B[0])  # the set's furthest point along e_0 (the set is symmetric about 0)
    AttainableMomentSet(B, lo, hi, origin=0.999 * corner)  # just inside: accepted


def test_auto_is_hrep_bit_for_bit_on_a_set_that_fits():
    B = np.random.default_rng(4).normal(size=(3, 8))
    ams = AttainableMomentSet(B, -np.ones(8), np.ones(8))
    d = np.random.default_rng(5).normal(size=(200, 3))
    assert np.array_equal(boundary_scale(ams, d), boundary_scale(ams, d, method="hrep"))


def test_the_8x40_set_is_refused_without_exhausting_memory():
    """C(40, 7) = 18.6 M subsets: the facets are not built (36.6 GB), the LP still answers."""
    B = np.random.default_rng(0).normal(size=(8, 40))
    ams = AttainableMomentSet(B, -np.ones(40), np.ones(40))
    assert not ams.facets_available
    d = np.random.default_rng(1).normal(size=(3, 8))
    lam = boundary_scale(ams, d)
    u = solve_rays(ams, d, method="lp:highs").u
    assert_allclose(u @ B.T, lam[:, None] * d, atol=1e-7 * np.abs(B).sum())


def test_limit_variable_is_validated(monkeypatch):
    assert facet_memory_limit() == FACET_MEMORY_LIMIT
    monkeypatch.setenv("ALLOC_FACET_MEMORY_LIMIT", "8e9")
    assert facet_memory_limit() == 8_000_000_000
    monkeypatch.setenv("ALLOC_FACET_MEMORY_LIMIT", "lots")
    with pytest.raises(InputError, match=r"ALLOC_FACET_MEMORY_LIMIT must be a positive number of bytes \(e.g. 8e9\); got 'lots'"):
        facet_memory_limit()


def test_an_unusable_limit_is_blamed_on_the_variable_not_the_set_file(monkeypatch, tmp_path):
    """Before: ``ALLOC_FACET_MEMORY_LIMIT=-1`` was reported as "set file '...': ALLOC_FACET_MEMORY_LIMIT must ..."."""
    from alloc.errors import SettingError
    from alloc.runtime.files import load_set

    path = tmp_path / "cube.json"
    path.write_text('{"B": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "u_min": [-1, -1, -1], "u_max": [1, 1, 1]}')
    for text in ("-1", "0", "nan", "lots"):
        monkeypatch.setenv("ALLOC_FACET_MEMORY_LIMIT", text)
        with pytest.raises(SettingError) as info:
            load_set(path)
        assert_message(info, "ALLOC_FACET_MEMORY_LIMIT", "positive number of bytes", f"'{text}'")
        assert "set file" not in str(info.value)
    monkeypatch.setenv("ALLOC_FACET_MEMORY_LIMIT", "8e9")
    assert facet_memory_limit() == 8_000_000_000 and load_set(path).n_facets == 6

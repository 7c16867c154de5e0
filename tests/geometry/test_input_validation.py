"""Input read as written: complex and text refused, magnitudes the closed forms cannot hold refused, inside them scale-free."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from alloc import AttainableMomentSet, boundary_scale
from alloc.errors import InputError, ShapeError

B = np.random.default_rng(0).normal(size=(3, 8))
LIMITS = (-np.ones(8), np.ones(8))


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (B + 1j, r"B must hold real numbers; got complex values \(dtype complex128\)"),
        ([[1, 2 + 0j], [3, 4]], r"B must hold real numbers; got complex values"),
        ([["1", "2"], ["3", "4"]], r"B must be an array of numbers; got text '1'"),
        ("1.5", r"B must be an array of numbers; got text '1.5'"),
    ],
)
def test_complex_and_text_are_refused(value, message):
    with pytest.raises(ShapeError, match=message):
        AttainableMomentSet(value, *LIMITS)


@pytest.mark.parametrize("scale", [1e-60, 1e-9, 1.0, 1e9, 1e60])
def test_lambda_is_scale_free_within_the_range(scale):
    """Scaling B by s and the directions by s leaves λ unchanged (to 1e-15) from 1e-60 to 1e60 for k = 3."""
    d = np.random.default_rng(1).normal(size=(200, 3))
    ref = boundary_scale(AttainableMomentSet(B, *LIMITS), d, method="hrep")
    lam = boundary_scale(AttainableMomentSet(B * scale, *LIMITS), d * scale, method="hrep")
    assert_allclose(lam, ref, rtol=1e-15 * 8)


@pytest.mark.parametrize(("scale", "k"), [(1e75, 3), (1e-75, 3), (1e155, 3), (1e25, 8)])
def test_magnitudes_past_float64_are_refused(scale, k):
    m = 12
    Bk = np.random.default_rng(2).normal(size=(k, m)) * scale
    with pytest.raises(InputError, match=r"the facet computation needs them within .*: rescale B's rows or the effector units"):
        AttainableMomentSet(Bk, -np.ones(m), np.ones(m))


def test_an_8_channel_set_at_1e18_still_builds():
    Bk = np.random.default_rng(2).normal(size=(8, 12))
    a = AttainableMomentSet(Bk * 1e18, -np.ones(12), np.ones(12))
    b = AttainableMomentSet(Bk, -np.ones(12), np.ones(12))
    assert a.n_facets == b.n_facets
    assert_allclose(a.offsets / 1e18, b.offsets, rtol=1e-12, atol=1e-12 * np.max(b.offsets))


def test_an_inertia_no_rigid_body_has_is_refused(tmp_path):
    from alloc.aircraft import load_plant
    from alloc.runtime.data import data_folder

    text = (data_folder() / "plants" / "quad4.toml").read_text()
    bad = text.replace("inertia_kg_m2 = { xx = 0.015, yy = 0.015, zz = 0.028 }", "inertia_kg_m2 = { xx = 0.015, yy = 0.015, zz = 0.040 }")
    assert bad != text
    path = tmp_path / "bad.toml"
    path.write_text(bad)
    with pytest.raises(InputError, match=r"violate the triangle inequality \(0.015 \+ 0.015 < 0.04\): no rigid body has this inertia"):
        load_plant(path)
    path.write_text(text.replace("zz = 0.028", "zz = 0.030"))  # the flat-plate limit I1 + I2 = I3 is a rigid body
    assert load_plant(path).inertia_kg_m2[2, 2] == 0.030


def test_rows_in_very_different_units_are_not_called_flat():
    """Rows scaled 1e-6, 1, 1e6 span R^3: hrep agrees with an LP (it had called the set flat and answered 0)."""
    import alloc

    scales = np.array([[1e-6], [1.0], [1e6]])
    Bw = np.random.default_rng(10).normal(size=(3, 8)) * scales
    ams = AttainableMomentSet(Bw, *LIMITS)
    assert ams.rank == 3 and not ams.is_flat
    d = alloc.uniform_directions(50, 3, seed=1) * scales.ravel()
    assert_allclose(boundary_scale(ams, d, method="hrep"), boundary_scale(ams, d, method="lp:highs"), rtol=1e-9)
    flat = np.random.default_rng(11).normal(size=(2, 8))
    Bf = np.vstack([flat, flat[0] + flat[1]]) * scales  # a plane, in the same units
    assert AttainableMomentSet(Bf, *LIMITS).rank == 2


def test_zero_directions_are_found_exactly_tiny_and_huge_rows_pass():
    import warnings

    from alloc._validate import as_directions
    from alloc.errors import DirectionError

    tiny_and_huge = np.array([[5e-324, 0.0, 0.0], [0.0, -5e-324, 0.0], [1e308, -1e308, 1e308]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the L1 sum of the huge row overflows: no warning, not zero
        np.testing.assert_array_equal(as_directions(tiny_and_huge, 3), tiny_and_huge)
    with pytest.raises(DirectionError, match=r"directions row 1 has zero length \(2 zero row\(s\) in all\)"):
        as_directions(np.array([[1.0, 0.0, 0.0], [0.0, -0.0, 0.0], [0.0, 0.0, 0.0]]), 3)

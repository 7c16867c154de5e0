"""What the box allocators share (:mod:`alloc.allocation._core`): the reference command u_o, the admissible command
nearest a preference that produces the origin, and the grouping of demands by their pattern of free effectors.

Every expected command is derived in the test's docstring (projections and KKT conditions by hand) or certified
by the KKT conditions with multipliers found by an independent LP; tolerances are stated per assertion.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_message
from numpy.testing import assert_allclose, assert_array_equal

from alloc.allocation._core import group_rows, reference_command
from alloc.errors import ShapeError


# ------------------------------------------------------------------------------ reference command
def test_reference_u_from_the_default_preference_in_the_limits():
    """B = [1 1], origin 1.  Limits [0.5, 1] x [0.1, 1]: u_pref = 0 moved into them is (0.5, 0.1) and
    u_o = (0.5, 0.1) + (1 - 0.6)/2 (1, 1) = (0.7, 0.3).  Limits [-1, -0.5] x [-1, -0.1], origin -1:
    u_pref = (-0.5, -0.1), u_o = (-0.7, -0.3).  An explicit u_pref = (1, 0.2) gives (0.9, 0.1)."""
    B = np.array([[1.0, 1.0]])
    w = np.ones(2)
    u = reference_command(B, np.array([0.5, 0.1]), np.ones(2), np.array([1.0]), w, None)
    assert_allclose(u, [0.7, 0.3], rtol=0, atol=1e-15)
    u = reference_command(B, -np.ones(2), np.array([-0.5, -0.1]), np.array([-1.0]), w, None)
    assert_allclose(u, [-0.7, -0.3], rtol=0, atol=1e-15)
    u = reference_command(B, np.array([0.5, 0.1]), np.ones(2), np.array([1.0]), w, [1.0, 0.2])
    assert_allclose(u, [0.9, 0.1], rtol=0, atol=1e-15)
    with pytest.raises(ShapeError) as info:
        reference_command(B, np.zeros(2), np.ones(2), np.array([1.0]), w, [1.0])
    assert_message(info, "u_pref", "length 1", "2")


def test_reference_u_on_a_limit_is_the_projection_itself():
    """B = I (exact pseudo-inverse), limits [0.25, 1]^2, origin (0.25, 0.5): u_pref = 0 moved into the limits is
    (0.25, 0.25) and u_o = (0.25, 0.5) lies exactly on the lower limit of u_0: admissible, taken as it is.
    Limits [0, 0.75]^2, origin (0.75, 0.5): u_o = (0.75, 0.5) exactly on the upper limit of u_0."""
    B = np.eye(2)
    u = reference_command(B, np.full(2, 0.25), np.ones(2), np.array([0.25, 0.5]), np.ones(2), None)
    assert_array_equal(u, [0.25, 0.5])
    u = reference_command(B, np.zeros(2), np.full(2, 0.75), np.array([0.75, 0.5]), np.ones(2), None)
    assert_array_equal(u, [0.75, 0.5])


def test_nearest_feasible_reference_with_an_upper_limit_active(capfd):
    """B = [1 1 1], origin 1.5, limits [0, 1] x [0, 1] x [0, 0.1], weights (1, 2, 1), u_pref = 0.  The weighted
    projection (0.6, 0.3, 0.6) breaks u_2 <= 0.1; the nearest admissible command has u_2 = 0.1 and shares the
    remaining 1.4 as 1/w: (14/15, 7/15, 0.1) (KKT: 2 w_j u_j = 28/15 for the free ones, 0.2 < 28/15 for u_2).
    Nothing is printed by the QP solver."""
    B = np.array([[1.0, 1.0, 1.0]])
    u = reference_command(B, np.zeros(3), np.array([1.0, 1.0, 0.1]), np.array([1.5]), np.array([1.0, 2.0, 1.0]), None)
    assert_allclose(u, [14 / 15, 7 / 15, 0.1], rtol=0, atol=1e-12)
    assert np.all(u >= 0.0) and np.all(u <= [1.0, 1.0, 0.1])
    assert abs(float((B @ u)[0]) - 1.5) <= 4e-16
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_nearest_feasible_reference_with_a_lower_limit_active():
    """B = [1 1 1], origin 0.3, limits [0, 1] x [0, 1] x [0.2, 1], u_pref = (0.5, 0.5, 0): the projection
    (0.267, 0.267, -0.233) breaks u_2 >= 0.2; the nearest admissible command is (0.05, 0.05, 0.2)
    (KKT: u_j - pref_j = -0.45 for the free ones; for u_2, 0.2 - 0 = 0.2 > -0.45, pushed down onto its limit)."""
    B = np.array([[1.0, 1.0, 1.0]])
    lo, hi = np.array([0.0, 0.0, 0.2]), np.ones(3)
    u = reference_command(B, lo, hi, np.array([0.3]), np.ones(3), [0.5, 0.5, 0.0])
    assert_allclose(u, [0.05, 0.05, 0.2], rtol=0, atol=1e-12)
    assert np.all(u >= lo) and np.all(u <= hi)
    assert abs(float((B @ u)[0]) - 0.3) <= 2e-16


def test_nearest_feasible_reference_off_centre_box_two_channels():
    """B = I (2 x 2) plus a third effector on channel 0: B = [[1, 0, 1], [0, 1, 0]], limits u_0 in [2, 3],
    u_1 in [-1, 1], u_2 in [-3, -2.5], origin (0, 0.5), u_pref = 0 -> (2, 0, -2.5).  Channel 1 fixes u_1 = 0.5;
    channel 0 needs u_0 + u_2 = 0: the projection (1.25, 0.5, -1.25) is outside; the nearest admissible
    (least squares from (2, -2.5) on u_0 + u_2 = 0 within the box) is u_0 = 2.5, u_2 = -2.5 (u_2 on its limit)."""
    B = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
    lo, hi = np.array([2.0, -1.0, -3.0]), np.array([3.0, 1.0, -2.5])
    u = reference_command(B, lo, hi, np.array([0.0, 0.5]), np.ones(3), None)
    assert_allclose(u, [2.5, 0.5, -2.5], rtol=0, atol=1e-12)
    assert np.all(u >= lo) and np.all(u <= hi)
    assert np.max(np.abs(B @ u - [0.0, 0.5])) <= 4e-16


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_nearest_feasible_reference_with_two_limits_active_in_turn(sign):
    """B = [1 1 1], limits [0, (1.2, 0.9, 0.1)], origin 2, u_pref = 0: the projection (2/3, 2/3, 2/3) breaks only
    u_2 <= 0.1, but sharing the rest equally would then break u_1 <= 0.9 too.  The nearest admissible command is
    (1, 0.9, 0.1) (KKT: the free u_0 = 1 = lambda/2; u_1 = 0.9 and u_2 = 0.1 both below it, held by their upper
    limits).  The mirror image (limits [(-1.2, -0.9, -0.1), 0], origin -2) gives (-1, -0.9, -0.1)."""
    B = np.array([[1.0, 1.0, 1.0]])
    bound = sign * np.array([1.2, 0.9, 0.1])
    lo, hi = np.minimum(bound, 0.0), np.maximum(bound, 0.0)
    u = reference_command(B, lo, hi, np.array([2.0 * sign]), np.ones(3), None)
    assert_allclose(u, sign * np.array([1.0, 0.9, 0.1]), rtol=0, atol=1e-12)
    assert np.all(u >= lo) and np.all(u <= hi)
    assert abs(float((B @ u)[0]) - 2.0 * sign) <= 4e-16


def test_nearest_feasible_reference_at_a_corner():
    """B = [1 1], limits [0, 0.5]^2, origin 1, u_pref = (1, 0): the projection (1, 0) is outside; the only
    admissible command producing 1 is the corner (0.5, 0.5)."""
    u = reference_command(np.array([[1.0, 1.0]]), np.zeros(2), np.full(2, 0.5), np.array([1.0]), np.ones(2), [1.0, 0.0])
    assert_allclose(u, [0.5, 0.5], rtol=0, atol=1e-12)
    assert np.all(u >= 0.0) and np.all(u <= 0.5)


def assert_nearest_admissible(B, lo, hi, origin, w, pref, u, *, tol):
    """KKT certificate of min sum w (u - pref)^2 s.t. B u = origin, lo <= u <= hi (a convex QP): u admissible
    to the last bit, B u = origin, and some multipliers lam (found by an LP, scipy's HiGHS) make
    g = w (u - pref) - B' lam zero on the free effectors, >= 0 at a lower limit and <= 0 at an upper one."""
    from scipy.optimize import linprog

    assert np.all(u >= lo) and np.all(u <= hi), u
    assert np.max(np.abs(B @ u - origin)) <= tol
    grad = w * (u - pref)
    at_lo, at_hi = u <= lo + tol, u >= hi - tol
    free = ~(at_lo | at_hi)
    slack = 1e3 * tol
    rows = [B.T[at_lo & ~at_hi], -B.T[at_hi & ~at_lo], B.T[free], -B.T[free]]
    rhs = [grad[at_lo & ~at_hi] + slack, -grad[at_hi & ~at_lo] + slack, grad[free] + slack, -grad[free] + slack]
    res = linprog(np.zeros(B.shape[0]), A_ub=np.vstack(rows), b_ub=np.concatenate(rhs), bounds=[(None, None)] * B.shape[0])
    assert res.status == 0, res.message


@pytest.mark.parametrize(
    "B,lo,hi,origin,w,pref",
    [
        ([[0, -2, -1, -3, -3], [-3, -2, 2, 1, 3]], [-1, -0.5, 0, -0.5, -0.5], [0.5, 1, 2, 0.5, 1.5], [-0.5, -0.5], [3, 1, 2, 3, 2], [-2, 1, 1, 1.5, -1.5]),
        ([[2, -2, -1, 1], [1, -2, 1, 1]], [0, -0.5, 0, 0], [0.5, 0, 1.5, 1], [1, 0.5], [2, 3, 1, 1], [1, -0.5, 2, -2]),
    ],
)
def test_nearest_feasible_reference_certified_by_kkt(B, lo, hi, origin, w, pref):
    """Weighted, two channels, several limits active at once (cases where a mis-scaled QP followed by the
    clip-and-polish lands elsewhere): the result is admissible and optimal by its KKT certificate."""
    B, lo, hi, origin, w, pref = (np.asarray(x, float) for x in (B, lo, hi, origin, w, pref))
    u = reference_command(B, lo, hi, origin, w, pref)
    assert_nearest_admissible(B, lo, hi, origin, w, pref, u, tol=1e-11)


# ---------------------------------------------------------------------------------- group_rows
@pytest.mark.parametrize("m", [3, 60, 62, 63, 70])
def test_group_rows_separates_rows_differing_in_one_effector(m):
    """Rows differing only in effector 0 (the least significant bit of a 60-bit code, lost in float64) are
    different groups; every row lands in the group of its own pattern, at any width."""
    a = np.ones(m, dtype=bool)
    b = a.copy()
    b[0] = False
    c = np.zeros(m, dtype=bool)
    c[m - 1] = True
    mask = np.array([a, b, a, c, b, a])
    groups = group_rows(mask)
    assert len(groups) == 3
    found = {tuple(rows.tolist()): pattern for pattern, rows in groups}
    assert sorted(found) == [(0, 2, 5), (1, 4), (3,)]
    for rows, pattern in found.items():
        assert_array_equal(pattern, mask[rows[0]])
    assert group_rows(np.zeros((0, m), dtype=bool)) == []
    single = group_rows(mask[[0, 2]])
    assert len(single) == 1 and list(single[0][1]) == [0, 1]

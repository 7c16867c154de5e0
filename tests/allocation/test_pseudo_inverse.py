"""The pseudo-inverse family (:mod:`alloc.allocation.pseudo`): pinv's scaling, wpinv's and rpi's weights, rpi/cgi
redistribution and daisy chaining, each on a problem whose answer is derived by hand in the test's docstring.

Tolerances are stated per assertion; "exact" (``atol=0``) means the arithmetic involved is exact in binary
floating point.  rpi/cgi against the loops of their sources are in ``test_redistribution_sources.py``.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from conftest import assert_message, identity_set
from numpy.testing import assert_allclose, assert_array_equal

from alloc import AttainableMomentSet
from alloc.allocation import DaisyOptions, PinvOptions, RpiOptions, allocate
from alloc.allocation.allocate import Prepared
from alloc.allocation.pseudo import daisy_allocate, pinv_allocate, redistribute_allocate
from alloc.errors import InputError, ShapeError


# --------------------------------------------------------------------------- pseudo-inverse
def test_pinv_scale_measures_the_room_from_the_reference():
    """B = I, origin (0.5, 0, 0), so u_o = (0.5, 0, 0): room up (0.5, 1, 1), room down (-1.5, -1, -1).
    d = (1, 0.5, 0): s = min(0.5/1, 1/0.5) = 0.5, u = (1, 0.25, 0).  d = (-2, 0.5, 0): s = min(1.5/2, 2) = 0.75,
    u = (-1, 0.375, 0).  d = (0.8, 0, 0): s = 0.5/0.8 = 0.625, u = (1, 0, 0).  The zero components limit nothing."""
    ams = identity_set([-1.0] * 3, [1.0] * 3, origin=[0.5, 0.0, 0.0])
    d = np.array([[1.0, 0.5, 0.0], [-2.0, 0.5, 0.0], [0.8, 0.0, 0.0]])
    res = allocate(ams, d, method="pinv", options=PinvOptions(saturation="scale"))
    assert_allclose(res.u, [[1.0, 0.25, 0.0], [-1.0, 0.375, 0.0], [1.0, 0.0, 0.0]], rtol=0, atol=1e-15)
    assert_array_equal(res.iterations, [1, 1, 1])


def test_pinv_scale_with_the_reference_on_a_limit():
    """Origin (1, 0, 0) on the face u_0 = 1: u_o = (1, 0, 0) has no room up along u_0, but a demand with no
    u_0 component is scaled by its own room only: d = (0, 2, 0) gives s = 0.5, u = (1, 1, 0)."""
    ams = identity_set([-1.0] * 3, [1.0] * 3, origin=[1.0, 0.0, 0.0])
    res = allocate(ams, [[0.0, 2.0, 0.0], [0.0, 0.0, -0.5]], method="pinv", options=PinvOptions(saturation="scale"))
    assert_allclose(res.u, [[1.0, 1.0, 0.0], [1.0, 0.0, -0.5]], rtol=0, atol=1e-15)
    prep = Prepared(ams, "pinv", {"saturation": "scale"})
    with warnings.catch_warnings(action="error"):
        u, it = pinv_allocate(prep.problem, np.array([[0.0, 2.0, 0.0], [0.0, 0.0, 0.0]]), "scale")
        uc, itc = pinv_allocate(prep.problem, np.array([[0.0, 2.0, 0.0]] * 5), "clip")
    assert_allclose(u, [[1.0, 1.0, 0.0], [1.0, 0.0, 0.0]], rtol=0, atol=1e-15)
    assert it.dtype == np.int64 and it.shape == (2,)
    assert itc.dtype == np.int64 and itc.shape == (5,)
    assert_allclose(uc, [[1.0, 1.0, 0.0]] * 5, rtol=0, atol=1e-15)


def test_pinv_scale_with_frame_bounds_excluding_the_reference():
    """Frame bounds that do not contain u_o = 0 (a rate-limited frame): no room, s = 0, u = u_o clipped.
    hi = (-0.2, 1, 1), d = (1, 1, 0): u = (-0.2, 0, 0).  lo = (0.2, -1, -1), d = (-1, 1, 0): u = (0.2, 0, 0)."""
    prep = Prepared(identity_set([-1.0] * 3, [1.0] * 3), "pinv", {"saturation": "scale"})
    out = prep.solve(np.array([[1.0, 1.0, 0.0]]), lo=np.array([-1.0, -1.0, -1.0]), hi=np.array([-0.2, 1.0, 1.0]))
    assert_array_equal(out.u, [[-0.2, 0.0, 0.0]])
    out = prep.solve(np.array([[-1.0, 1.0, 0.0]]), lo=np.array([0.2, -1.0, -1.0]), hi=np.array([1.0, 1.0, 1.0]))
    assert_array_equal(out.u, [[0.2, 0.0, 0.0]])


def test_weights_messages():
    ams = identity_set([-1.0] * 3, [1.0] * 3)
    with pytest.raises(ShapeError) as info:
        allocate(ams, [0.1, 0.0, 0.0], method="wpinv", options={"weights": [1.0, 2.0]})
    assert_message(info, "weights", "length 2", "3")
    with pytest.raises(InputError) as info:
        allocate(ams, [0.1, 0.0, 0.0], method="rpi", options={"weights": [1.0, -2.0, 1.0]})
    assert_message(info, "weights", "positive", "effector 1", "-2")


# B = [1 2 4] (k = 1 would be refused; a second, unused channel row of zeros plus an independent effector
# keeps the set full-dimensional): rows (1, 2, 4, 0) and (0, 0, 0, 1).
B_RPI = np.array([[1.0, 2.0, 4.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
LO_RPI, HI_RPI = np.array([-1.0, -0.7, -1.0, -1.0]), np.array([1.0, 0.7, 1.0, 1.0])


@pytest.mark.parametrize("method", ["rpi", "cgi"])
def test_redistribution_two_passes_known_answer(method):
    """Demand (6, 0): pinv gives (6, 12, 24)/21 = (0.286, 0.571, 1.143, 0); u_2 saturates at 1 and the missing
    0.571 goes to u_0, u_1 along (1, 2)/5: (0.4, 0.8).  u_1 now exceeds 0.7: it saturates and u_0 takes the
    rest, 6 - 1.4 - 4 = 0.6.  u = (0.6, 0.7, 1, 0), met, 3 solves.  (-6, 0) is the mirror image.
    A small demand (0.21, 0) is met by pinv alone (one solve) and is not touched by the other rows' passes.
    (10, 0) is beyond the set (max 6.4): pinv (10, 20, 40)/21 breaks u_1 and u_2 at once; u_0 then takes the
    missing 4.12 and saturates; the last free effector (channel 1's) has nothing to add: u = (1, 0.7, 1, 0),
    error 3.6, 3 solves."""
    ams = AttainableMomentSet(B_RPI, LO_RPI, HI_RPI)
    d = np.array([[6.0, 0.0], [-6.0, 0.0], [0.21, 0.0], [10.0, 0.0]])
    res = allocate(ams, d, method=method)
    expected = [[0.6, 0.7, 1.0, 0.0], [-0.6, -0.7, -1.0, 0.0], [0.01, 0.02, 0.04, 0.0], [1.0, 0.7, 1.0, 0.0]]
    assert_allclose(res.u, expected, rtol=0, atol=1e-14)
    assert_array_equal(res.iterations, [3, 3, 1, 3])
    assert list(res.status) == ["met", "met", "met", "unmet"]
    assert res.error[3] == pytest.approx(3.6, rel=1e-14)
    one = allocate(ams, d[:1], method=method, options=RpiOptions(max_iter=1) if method == "rpi" else {"max_iter": 1})
    # one pass: the clipped iterate (0.4, 0.7, 1, 0) with error 0.2 is the best so far
    assert_allclose(one.u, [[0.4, 0.7, 1.0, 0.0]], rtol=0, atol=1e-14)
    assert_array_equal(one.iterations, [2])
    prep = Prepared(ams, method, None)
    u, it = redistribute_allocate(prep.problem, d, mode=method, max_iter=4)
    assert it.dtype == np.int64
    assert_allclose(u, expected, rtol=0, atol=1e-14)


# ------------------------------------------------------------------------------------ daisy
def test_daisy_starts_from_the_reference_clipped_into_the_frame():
    """B = [[1, 1], [0, 0]] + an extra effector for channel 2; groups [[0], [1, 2]].  Frame lo = (-1, 0.5, -1):
    the start is u_o = 0 clipped, (0, 0.5, 0); group 0 makes what is left of 0.6: u_0 = 0.1.
    Frame hi = (1, -0.5, 1), demand -0.6: start (0, -0.5, 0), u_0 = -0.1."""
    B = np.array([[1.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    ams = AttainableMomentSet(B, -np.ones(3), np.ones(3))
    prep = Prepared(ams, "daisy", DaisyOptions(groups=[[0], [1, 2]]))
    out = prep.solve(np.array([[0.6, 0.0]]), lo=np.array([-1.0, 0.5, -1.0]), hi=np.ones(3))
    assert_allclose(out.u, [[0.1, 0.5, 0.0]], rtol=0, atol=1e-15)
    out = prep.solve(np.array([[-0.6, 0.0]]), lo=-np.ones(3), hi=np.array([1.0, -0.5, 1.0]))
    assert_allclose(out.u, [[-0.1, -0.5, 0.0]], rtol=0, atol=1e-15)
    _u, it = daisy_allocate(prep.problem, np.zeros((4, 2)), prep.kernel.groups)
    assert it.dtype == np.int64 and list(it) == [2] * 4


@pytest.mark.parametrize(
    "groups,parts",
    [
        (None, ("'daisy'", "options.groups", "priority order")),
        (5, ("groups", "sequence of index sequences", "int")),
        ("01", ("groups", "sequence of index sequences", "str")),
        ([5], ("groups[0]", "sequence of effector indices", "int")),
        ([[0], []], ("groups[1]", "empty", "at least one effector")),
        ([[0.0, 1.0]], ("groups[0]", "integers", "float64")),
        ([[0], [4]], ("groups[1]", "index 4", "0 <= index < 4")),
        ([[-1, 2]], ("groups[0]", "index -1", "0 <= index < 4")),
        ([[0, 1], [1]], ("groups", "disjoint", "effector 1", "group 1")),
        ([], ("groups", "empty", "at least one effector group")),
    ],
)
def test_daisy_group_messages(groups, parts):
    ams = AttainableMomentSet(np.array([[1.0, 0, 1, 0], [0, 1.0, 0, 1]]), -np.ones(4), np.ones(4))
    with pytest.raises(InputError) as info:
        allocate(ams, [0.1, 0.0], method="daisy", options={"groups": groups})
    assert_message(info, *parts)

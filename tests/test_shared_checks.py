"""The shared input checks, tolerances and small helpers: one definition, the messages users read."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import assert_message

from alloc import _tolerances
from alloc._helpers import finite_or_none, format_duration, readonly
from alloc._validate import as_count, as_real_array, check_finite
from alloc.errors import InputError, NonFiniteError, ShapeError


@pytest.mark.parametrize(("value", "expected"), [(0, 0), (7, 7), (np.int64(3), 3), (np.uint8(255), 255)])
def test_as_count_returns_python_ints(value, expected):
    out = as_count(value, "n", minimum=0)
    assert out == expected
    assert type(out) is int


@pytest.mark.parametrize(
    ("value", "minimum", "maximum", "expected", "found"),
    [
        (-1, 0, None, "non-negative integer", "-1"),
        (0, 1, None, "positive integer", "0"),
        (True, 1, None, "positive integer", "True"),
        (2.0, 1, None, "positive integer", "2.0"),
        ("3", 1, None, "positive integer", "'3'"),
        (1, 2, None, "integer >= 2", "1"),
        (5, 0, 4, "integer in 0..4", "5"),
        (-3, -2, 1, "integer in -2..1", "-3"),
    ],
)
def test_as_count_names_argument_found_and_expected(value, minimum, maximum, expected, found):
    with pytest.raises(InputError) as info:
        as_count(value, "n", minimum=minimum, maximum=maximum)
    assert_message(info, "n", expected, found)


def test_as_count_bounds_are_inclusive_and_expected_text_is_the_callers():
    assert as_count(4, "n", minimum=4, maximum=4) == 4
    with pytest.raises(InputError) as info:
        as_count(0, "k", minimum=1, expected="a positive number of channels")
    assert_message(info, "k", "a positive number of channels", "0")


def test_as_real_array_is_the_no_copy_fast_path():
    a = np.arange(6.0).reshape(2, 3)
    assert as_real_array(a, "a", ndim=2, shape_text="(F, r)") is a
    f = np.asfortranarray(a)
    out = as_real_array(f, "a", ndim=2, shape_text="(F, r)")
    assert out.flags.c_contiguous and np.array_equal(out, a)
    ints = as_real_array(np.array([1, 2], dtype=np.int32), "b", ndim=1, shape_text="(F,)")
    assert ints.dtype == np.float64 and ints.tolist() == [1.0, 2.0]


@pytest.mark.parametrize("value", [np.array([True, False]), np.array([1j, 2]), np.array(["x", "y"])])
def test_as_real_array_refuses_non_real_dtypes(value):
    with pytest.raises(InputError) as info:
        as_real_array(value, "b", ndim=1, shape_text="(F,)")
    assert_message(info, "b", "real numbers", f"dtype {value.dtype}", "float64")


def test_as_real_array_refuses_other_dimensions():
    with pytest.raises(ShapeError) as info:
        as_real_array(np.zeros(3), "d", ndim=2, shape_text="(n, r)")
    assert_message(info, "d", "(n, r)", "(3,)")


def test_check_finite_names_first_bad_entry():
    check_finite(np.ones((2, 2)), "x")
    arr = np.array([[1.0, 2.0], [np.inf, np.nan]])
    with pytest.raises(NonFiniteError) as info:
        check_finite(arr, "x")
    assert_message(info, "x", "finite", "inf", "(1, 0)")


def test_readonly_copies_and_freezes():
    src = np.asfortranarray(np.arange(6).reshape(2, 3))
    out = readonly(src)
    assert out.dtype == src.dtype and out.flags.c_contiguous and not out.flags.writeable
    assert np.array_equal(out, src) and not np.shares_memory(out, src)
    assert src.flags.writeable  # the caller's array is left writable
    with pytest.raises(ValueError):
        out[0, 0] = 1
    as_float = readonly([1, 2], float)
    assert as_float.dtype == np.float64 and as_float.tolist() == [1.0, 2.0]


@pytest.mark.parametrize(("value", "expected"), [(1.5, 1.5), (np.float32(0.25), 0.25), (-0.0, -0.0), (math.inf, None), (-math.inf, None), (math.nan, None)])
def test_finite_or_none(value, expected):
    out = finite_or_none(value)
    assert out == expected and (out is None or type(out) is float)


def test_each_shared_tolerance_has_one_definition():
    """Modules that use a shared tolerance hold the very object of alloc._tolerances, and no module assigns one."""
    import pathlib

    import alloc
    from alloc.controllability import containment, worst_direction
    from alloc.geometry import ams, kernels, triangles, triangulation, zonotope
    from alloc.rays import geometric
    from alloc.rays.lp import _proof, _scaled_lp

    assert triangles.FACING_TOL is _tolerances.FACING_TOL and worst_direction.FACING_TOL is _tolerances.FACING_TOL
    assert triangulation.RANK_TOL is zonotope.RANK_TOL is _scaled_lp.RANK_TOL is _tolerances.RANK_TOL
    assert triangles.ZERO_OFFSET_TOL is ams.ZERO_OFFSET_TOL is _tolerances.ZERO_OFFSET_TOL
    assert geometric.LEAVE_TOL is _proof.LEAVE_TOL is _tolerances.LEAVE_TOL
    assert ams.ORIGIN_TOL is triangles.ORIGIN_TOL is _tolerances.ORIGIN_TOL
    assert containment.SUPPORT_TOL is _tolerances.SUPPORT_TOL and zonotope.NORMAL_TOL is _tolerances.NORMAL_TOL
    for fn in (kernels.ray_scale_fused, kernels.ray_scale_tiled, zonotope.ray_scale_hrep):
        assert fn.__kwdefaults__["facing_tol"] == _tolerances.FACING_TOL
    root = pathlib.Path(alloc.__file__).parent
    names = tuple(_tolerances.__all__)
    for path in root.rglob("*.py"):
        if path.name == "_tolerances.py":
            continue
        for line in path.read_text(encoding="utf-8").splitlines():
            stripped = line.lstrip()
            assert not any(stripped.startswith((f"{n} =", f"{n}:", f"_{n} =")) for n in names), (path, line)
            assert not stripped.startswith(("def _readonly(", "def _finite_or_none(")), (path, line)
            if path.name != "_helpers.py":  # durations are written as text in one place
                assert not stripped.startswith(("def format_seconds(", "def _format_seconds(", "def _duration(", "def fmt_time(",
                                                "def format_duration(")), (path, line)


@pytest.mark.parametrize(("seconds", "style", "text"), [
    (28.3e-6, "si", "28.3 µs"), (999.96e-6, "si", "1 ms"), (3e-10, "si", "0.3 ns"), (float("nan"), "si", "-"),
    (245.0, "clock", "4 min 05 s"), (59.4, "clock", "59.4 s"), (3725.0, "clock", "1 h 02 min"), (-1.0, "clock", "-"),
    (90.0, "estimate", "90 s"), (2000.0, "estimate", "33.3 min"), (230400.0, "estimate", "64 h"), (float("inf"), "estimate", "-"),
])
def test_format_duration_styles(seconds, style, text):
    assert format_duration(seconds, style) == text


def test_format_duration_names_a_bad_style():
    from alloc.errors import InputError

    with pytest.raises(InputError, match="style must be one of si, clock, estimate; got 'hours'"):
        format_duration(1.0, "hours")

"""The design optimizer's compiled inner loop against its numpy reference and closed forms.

* ``facets_small`` (``facets_for_rays`` for r = 2, 3): kept subsets and unit
  normals bit for bit the reference's, offsets within 4 r eps
  of the terms' magnitude (the dot products' order differs from OpenBLAS's gemv);
* ``ray_scale_inverse``: its reciprocal is ``ray_scale_fused``'s λ bit for bit;
* ``hover_cost_kernel``: each verdict (flat, outside, touching, unbounded)
  on a set built for it, and Σ w max_i |d_i| on a cube (the closed form);
* ``tilt_effectiveness``: B(t) of every built-in plant within 4 ulp of
  ``effectiveness_matrix`` / ``force_moment_matrix``;
* ``DesignProblem``: the compiled cost and the failure costs equal the numpy
  route (``ALLOC_RAY_KERNEL=numpy``) to 1e-13 relative, on random designs.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from alloc.aircraft import load_plant
from alloc.aircraft.rotors import (
    effectiveness_matrix,
    force_moment_matrix,
    tilt_effectiveness,
)
from alloc.controllability.design import (
    EFFECTIVENESS_CACHE,
    INFEASIBLE_COST,
    DesignProblem,
)
from alloc.errors import InputError, ShapeError
from alloc.geometry import facet_updates as fu
from alloc.geometry import kernels
from alloc.geometry import zonotope as zt
from alloc.geometry.ams import ORIGIN_TOL, ZERO_OFFSET_TOL
from alloc.runtime.data import builtin_plants

EPS = np.finfo(float).eps
needs_numba = pytest.mark.skipif(not kernels.numba_available(), reason="numba is not installed")


def _random_generators(rng: np.random.Generator, r: int, m: int, trial: int) -> np.ndarray:
    G = rng.normal(size=(r, m)) * 10.0 ** rng.uniform(-3, 3, size=m)
    if trial % 5 == 0 and m >= 2:
        G[:, 1] = 2.5 * G[:, 0]  # parallel generators: their pair has no normal
    if trial % 7 == 0:
        G = np.round(G)  # integer entries: exact ties and zero products
    return G


@needs_numba
@pytest.mark.parametrize("r", [2, 3])
def test_compiled_facets_equal_the_reference(r):
    rng = np.random.default_rng(10 + r)
    sizes = [r - 1, r, 5, 7, 8, 9, 16, 17, 24, 40, 130, 200] if r == 2 else [2, 3, 5, 7, 8, 9, 16, 17, 24]
    for trial, m in enumerate(sizes * 8):
        G = _random_generators(rng, r, m, trial)
        c = rng.normal(size=r) * 10.0 ** rng.uniform(-2, 2)
        try:
            ref_normals, ref_offsets = fu._facets_numpy(G, c)
        except InputError as err:
            with pytest.raises(InputError, match="numerically flat"):
                fu._facets_compiled(G, c)
            assert "numerically flat" in str(err)
            continue
        normals, offsets = fu._facets_compiled(G, c)
        np.testing.assert_array_equal(normals, ref_normals)
        # the terms' magnitude bounds the rounding of n . c + sum_j |n . g_j| (the two can cancel)
        magnitude = np.abs(ref_normals) @ np.abs(c) + np.abs(ref_normals) @ np.abs(G).sum(axis=1)
        assert np.all(np.abs(offsets - ref_offsets) <= 4 * r * EPS * magnitude), (r, m, trial)


@needs_numba
def test_compiled_facets_of_a_cube_are_its_six_faces():
    normals, offsets = fu._facets_compiled(2.0 * np.eye(3), np.array([0.5, 0.0, 0.0]))
    np.testing.assert_array_equal(normals, [[0, 0, 1], [0, -1, 0], [1, 0, 0], [0, 0, -1], [0, 1, 0], [-1, 0, 0]])
    np.testing.assert_array_equal(offsets, [2.0, 2.0, 2.5, 2.0, 2.0, 1.5])


def test_facets_for_rays_takes_the_compiled_route_only_for_r_2_and_3(monkeypatch):
    G = np.random.default_rng(3).normal(size=(4, 6))
    c = np.zeros(4)
    monkeypatch.setattr(fu, "_facets_compiled", lambda *a: pytest.fail("r = 4 has no compiled facets"))
    normals, offsets = fu.facets_for_rays(G, c)
    assert normals.shape == (2 * 20, 4) and np.all(offsets > 0)


@needs_numba
def test_inverse_scale_is_the_reciprocal_of_the_fused_ray_scale():
    rng = np.random.default_rng(5)
    for r in (2, 3, 4, 5, 7):
        G = rng.normal(size=(r, 9))
        facets = zt.zonotope_facets(G, 0.2 * rng.normal(size=r) / r)
        d = rng.normal(size=(1000, r))
        inverse = kernels.ray_scale_inverse(facets.normals, facets.offsets, d)
        scale, _ = kernels.ray_scale_fused(facets.normals, facets.offsets, d)
        np.testing.assert_array_equal(1.0 / inverse, scale)
        np.testing.assert_allclose(kernels.ray_scale_inverse(facets.normals, facets.offsets, d, backend="numpy"), inverse, rtol=4 * r * 2.0**-52, atol=0)


@needs_numba
def test_inverse_scale_of_an_unbounded_set_and_of_no_facets():
    normals = np.array([[1.0, 0.0], [0.0, 1.0]])  # x <= 1, y <= 2: a quadrant
    d = np.array([[1.0, 1.0], [-1.0, 0.5], [-1.0, -1.0]])
    np.testing.assert_array_equal(kernels.ray_scale_inverse(normals, np.array([1.0, 2.0]), d), [1.0, 0.25, -0.5])
    np.testing.assert_array_equal(kernels.ray_scale_inverse(np.zeros((0, 2)), np.zeros(0), d), [-np.inf] * 3)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_inverse_scale_refuses_a_start_point_on_the_boundary(backend):
    if backend == "numba" and not kernels.numba_available():
        pytest.skip("numba is not installed")
    with pytest.raises(InputError, match=r"offsets must be positive .* got 0.0 at index 1; use ray_scale_fused"):
        kernels.ray_scale_inverse(np.eye(2), np.array([1.0, 0.0]), np.ones((3, 2)), backend=backend)


def _kernel_cost(G, centre, origin, d, w):
    kernel = kernels._numba_module()
    r, m = G.shape
    pairs = m if r == 2 else m * (m - 1) // 2
    normals, offsets = np.empty((2 * pairs, r)), np.empty(2 * pairs)
    status, kept, cost = kernel.hover_cost_kernel(
        np.ascontiguousarray(G, float), np.asarray(centre, float), np.asarray(origin, float), np.ascontiguousarray(d, float),
        np.asarray(w, float), zt.NORMAL_TOL, zt.RANK_TOL, ORIGIN_TOL, ZERO_OFFSET_TOL, normals, offsets, np.empty(len(w)),
    )
    return kernel, status, kept, cost, normals[: 2 * kept], offsets[: 2 * kept]


@needs_numba
def test_hover_cost_of_a_cube_is_the_sum_of_max_norms():
    rng = np.random.default_rng(2)
    d = rng.normal(size=(777, 3))
    w = rng.uniform(0.5, 2.0, size=777)
    kernel, status, kept, cost, _, _ = _kernel_cost(np.eye(3), [1.0, 0.0, 0.0], [1.0, 0.0, 0.0], d, w)
    assert status == kernel.OK and kept == 3
    # the unit cube seen from its centre: 1/λ(d) = max_i |d_i|
    assert cost == pytest.approx(float(np.sum(w * np.max(np.abs(d), axis=1))), rel=1e-15, abs=0)
    kernel, status, _, cost, _, _ = _kernel_cost(np.diag([2.0, 1.0]), [0.0, 0.0], [1.0, 0.0], d[:, :2], w)
    # the 4 x 2 rectangle seen from (1, 0): λ(d) = min((3 or 1)/|d_x|, 1/|d_y|)
    exit_x = np.where(d[:, 0] > 0, 1.0, 3.0)
    assert status == kernel.OK
    assert cost == pytest.approx(float(np.sum(w * np.maximum(np.abs(d[:, 0]) / exit_x, np.abs(d[:, 1])))), rel=1e-15, abs=0)


@needs_numba
def test_hover_cost_verdicts():
    d = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.5]])
    w = np.ones(2)
    kernel = kernels._numba_module()
    flat = np.array([[1.0, 0.0, 1.0, 2.0], [0.0, 1.0, 1.0, -1.0], [0.0, 0.0, 0.0, 0.0]])
    assert _kernel_cost(flat, np.zeros(3), np.zeros(3), d, w)[1] == kernel.FLAT
    assert _kernel_cost(np.eye(3), np.zeros(3), [1.5, 0.0, 0.0], d, w)[1] == kernel.OUTSIDE
    # on the face x = 1: the face's offset is snapped to 0 and the λ route takes over
    _, status, kept, _, normals, offsets = _kernel_cost(np.eye(3), np.zeros(3), [1.0, 0.0, 0.0], d, w)
    assert status == kernel.TOUCHING and kept == 3
    assert offsets[np.flatnonzero(normals[:, 0] == 1.0)[0]] == 0.0
    # within ORIGIN_TOL * size outside still counts as on the face, beyond it as outside
    assert _kernel_cost(np.eye(3), np.zeros(3), [1.0 + 0.5 * ORIGIN_TOL * 3, 0.0, 0.0], d, w)[1] == kernel.TOUCHING
    assert _kernel_cost(np.eye(3), np.zeros(3), [1.0 + 2.0 * ORIGIN_TOL * 3, 0.0, 0.0], d, w)[1] == kernel.OUTSIDE


@pytest.mark.parametrize("name", builtin_plants())
def test_tilt_effectiveness_equals_the_rotor_model(name):
    plant = load_plant(name)
    rng = np.random.default_rng(len(name))
    for unscaled, reference in ((False, effectiveness_matrix), (True, force_moment_matrix)):
        for channels in (("n_z", "p_dot", "q_dot", "r_dot"), ("r_dot", "n_z")):
            B_of = tilt_effectiveness(plant, channels, unscaled=unscaled)
            assert not B_of.constant.flags.writeable
            for _ in range(50):
                t = rng.uniform(-np.pi, np.pi, plant.n_rotors)
                ref = reference(plant, t, channels)
                assert np.max(np.abs(B_of(t) - ref)) <= 4 * np.spacing(np.max(np.abs(ref)))


def test_tilt_effectiveness_refuses_a_wrong_number_of_tilts():
    B_of = tilt_effectiveness(load_plant("evtol8"))
    with pytest.raises(ShapeError, match=r"tilts must have shape \(8,\); got shape \(3,\)"):
        B_of(np.zeros(3))


def test_rotor_arrays_are_the_rotors_vectors_read_only():
    plant = load_plant("evtol8")
    arrays = plant.rotor_arrays
    assert arrays is plant.rotor_arrays  # built once
    for i, rotor in enumerate(plant.rotors):
        np.testing.assert_array_equal(arrays.positions_m[i], rotor.position_m)
        np.testing.assert_array_equal(arrays.tilt_cross_thrust[i], np.cross(rotor.tilt_axis, rotor.thrust_axis))
        np.testing.assert_allclose(arrays.tilt_along_thrust[i], rotor.tilt_axis * np.dot(rotor.tilt_axis, rotor.thrust_axis), rtol=0, atol=1e-16)
        assert arrays.spins[i] == rotor.spin
    with pytest.raises(ValueError, match="read-only"):
        arrays.positions_m[0, 0] = 1.0


@pytest.fixture(scope="module")
def problems():
    plant = load_plant("evtol8")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ALLOC_RAY_KERNEL", "numpy")
        reference = DesignProblem(plant, failure_objective="worst")
    return DesignProblem(plant, failure_objective="worst"), reference


@needs_numba
def test_compiled_design_cost_equals_the_numpy_route(problems):
    fast, reference = problems
    assert fast._compiled and not reference._compiled
    rng = np.random.default_rng(11)
    plant = fast.plant
    designs = [plant.tilts_rad + rng.uniform(-0.4, 0.4, 8) for _ in range(40)] + [np.full(8, np.radians(89.0))]
    infeasible = 0
    for t in designs:
        j_fast, j_ref = fast.nominal_cost(t), reference.nominal_cost(t)
        if j_ref == INFEASIBLE_COST:
            infeasible += 1
            assert j_fast == INFEASIBLE_COST
            continue
        assert j_fast == pytest.approx(j_ref, rel=1e-13, abs=0)
        assert j_fast == pytest.approx(float(np.sum(fast.a_required / fast.attainable(t))), rel=1e-14, abs=0)
        np.testing.assert_allclose(fast.failure_costs(t), reference.failure_costs(t), rtol=1e-13, atol=0)
    assert infeasible >= 1  # tilted to 89 deg, the rotors cannot hold hover


def test_design_problem_keeps_a_bounded_number_of_read_only_matrices(problems):
    fast, _ = problems
    base = fast.plant.tilts_rad
    first = fast.effectiveness(base)
    assert not first.flags.writeable and fast.effectiveness(base) is first
    for i in range(1, EFFECTIVENESS_CACHE + 1):
        fast.effectiveness(base + i * 1e-6)
    assert len(fast._effectiveness_cache) == EFFECTIVENESS_CACHE
    assert fast.effectiveness(base) is not first  # the oldest was evicted
    np.testing.assert_array_equal(fast.effectiveness(base), first)


def _one_off(B, u_min, u_max, fixed, origin, d, w):
    kernel = kernels._numba_module()
    m = B.shape[1]
    status, costs = np.empty(m, dtype=np.int64), np.empty(m)
    kernel.one_off_costs_kernel(
        np.ascontiguousarray(B, float), np.asarray(u_min, float), np.asarray(u_max, float), np.asarray(fixed, float),
        np.asarray(origin, float), np.ascontiguousarray(d, float), np.asarray(w, float),
        zt.NORMAL_TOL, zt.RANK_TOL, ORIGIN_TOL, ZERO_OFFSET_TOL, status, costs,
    )
    return kernel, status, costs


@needs_numba
def test_one_off_costs_of_doubled_axes_are_the_closed_form():
    # B = [I | I], u in [-1, 1]: the cube [-2, 2]^3; with effector j off (u_j = 0) axis j mod 3 shrinks to [-1, 1]
    rng = np.random.default_rng(4)
    d = rng.normal(size=(1000, 3))
    w = rng.uniform(0.5, 2.0, size=1000)
    kernel, status, costs = _one_off(np.hstack([np.eye(3), np.eye(3)]), -np.ones(6), np.ones(6), np.zeros(6), np.zeros(3), d, w)
    assert list(status) == [kernel.OK] * 6
    for j in range(6):
        widths = np.full(3, 2.0)
        widths[j % 3] = 1.0
        assert costs[j] == pytest.approx(float(np.sum(w * np.max(np.abs(d) / widths, axis=1))), rel=1e-15, abs=0)


@needs_numba
def test_one_off_costs_verdicts():
    d = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]])
    w = np.ones(3)
    kernel, status, _ = _one_off(np.eye(3), -np.ones(3), np.ones(3), np.zeros(3), np.zeros(3), d, w)
    assert list(status) == [kernel.FLAT] * 3  # two generators left span a plane
    # hover at x = 1.5: inside the nominal [-2, 2] but outside [-1, 1] when an x effector is off
    B = np.hstack([np.eye(3), np.eye(3)])
    kernel, status, costs = _one_off(B, -np.ones(6), np.ones(6), np.zeros(6), [1.5, 0.0, 0.0], d, w)
    assert list(status) == [kernel.OUTSIDE, kernel.OK, kernel.OK, kernel.OUTSIDE, kernel.OK, kernel.OK]
    assert costs[1] == pytest.approx(1 / 0.5 + 1 / 1.0 + 1 / 2.0, rel=1e-15)  # exits at x = 2, y = 1, z = -2
    # hover at x = 1 with an x effector off: on the face x = 1 of the failed set
    kernel, status, _ = _one_off(B, -np.ones(6), np.ones(6), np.zeros(6), [1.0, 0.0, 0.0], d, w)
    assert status[0] == kernel.TOUCHING and status[1] == kernel.OK
    # a stuck effector (u_j fixed at its upper limit) moves the centre: x-range [0, 2]
    kernel, status, costs = _one_off(B, -np.ones(6), np.ones(6), [1.0, 0, 0, 0, 0, 0], [0.5, 0.0, 0.0], d, w)
    assert status[0] == kernel.OK
    assert costs[0] == pytest.approx(1 / 1.5 + 1 / 2.0 + 1 / 2.0, rel=1e-15)


@needs_numba
def test_failure_costs_take_the_compiled_route_only_for_fixed_inputs(problems, monkeypatch):
    fast, reference = problems
    t = fast.plant.tilts_rad + 0.05
    degraded = [(fast.plant.u_min, np.where(np.arange(8) == j, 0.5 * fast.plant.u_max, fast.plant.u_max)) for j in range(8)]
    monkeypatch.setattr(fast, "_failure_limits", degraded)
    monkeypatch.setattr(reference, "_failure_limits", degraded)
    assert fast._compiled_failure_costs(fast.effectiveness(t), degraded, list(range(8))) is None
    np.testing.assert_allclose(fast.failure_costs(t), reference.failure_costs(t), rtol=1e-13, atol=0)


def test_auto_runs_numpy_until_enough_work_was_asked(monkeypatch):
    monkeypatch.delenv("ALLOC_RAY_KERNEL", raising=False)
    monkeypatch.setattr(kernels, "_NUMBA_MODULE", "alloc.geometry.a_module_never_imported")
    monkeypatch.setattr(kernels, "_auto_scores", 0)
    assert kernels.call_backend(kernels.FIRST_LOAD_SCORES // 2) == "numpy"
    assert kernels.call_backend(kernels.FIRST_LOAD_SCORES // 2 - 1) == "numpy"
    assert kernels._auto_scores == kernels.FIRST_LOAD_SCORES - 1
    assert kernels.call_backend(1) == kernels.kernel_backend()  # the work adds up: compiled from now on
    monkeypatch.setenv("ALLOC_RAY_KERNEL", "numpy")
    assert kernels.call_backend(1) == "numpy"
    monkeypatch.setenv("ALLOC_RAY_KERNEL", "bogus")
    with pytest.raises(InputError, match="environment variable ALLOC_RAY_KERNEL must be one of auto, numba, numpy; got 'bogus'"):
        kernels.call_backend(1)


@needs_numba
def test_auto_uses_the_loaded_compiled_module_for_any_call(monkeypatch):
    monkeypatch.delenv("ALLOC_RAY_KERNEL", raising=False)
    kernels._numba_module()  # loaded
    assert kernels.call_backend(1) == "numba"
    monkeypatch.setenv("ALLOC_RAY_KERNEL", "numba")
    assert kernels.call_backend(1) == "numba"


def test_a_one_shot_rms_analysis_does_not_import_numba():
    code = (
        "import sys; from alloc.aircraft import load_plant; from alloc.controllability.rms import analyse; "
        "r = analyse(load_plant('quad4')); print('numba' in sys.modules, r.n_directions)"
    )
    env = {k: v for k, v in os.environ.items() if k != "ALLOC_RAY_KERNEL"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert out.stdout.split() == ["False", "3456"]


def _fast_and_reference(plant, **options):
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ALLOC_RAY_KERNEL", "numpy")
        reference = DesignProblem(plant, **options)
    return DesignProblem(plant, **options), reference


@needs_numba
@pytest.mark.parametrize("channels", [("n_z", "r_dot"), ("n_z", "p_dot", "r_dot"), ("n_z", "p_dot", "q_dot", "r_dot")])
def test_compiled_costs_with_a_lower_speed_limit_and_other_channels(channels):
    """ω_min > 0 (so u_min + u_max differs from u_max - u_min), two, three and four channels (four: the numpy route)."""
    from dataclasses import replace

    plant = replace(load_plant("evtol8"), omega_min_rad_s=150.0)
    fast, reference = _fast_and_reference(plant, failure_objective="mean", channels=channels)
    rng = np.random.default_rng(len(channels))
    for t in [plant.tilts_rad + rng.uniform(-0.3, 0.3, 8) for _ in range(6)]:
        assert fast.nominal_cost(t) == pytest.approx(reference.nominal_cost(t), rel=1e-13, abs=0)
        np.testing.assert_allclose(fast.failure_costs(t), reference.failure_costs(t), rtol=1e-13, atol=0)
        lo, hi = fast._failure_limits[2]
        assert fast.nominal_cost(t, (lo, hi)) == pytest.approx(reference.nominal_cost(t, (lo, hi)), rel=1e-13, abs=0)
        assert fast.nominal_cost(t, (lo, hi)) == pytest.approx(fast.failure_costs(t)[2], rel=1e-13, abs=0)


@needs_numba
def test_compiled_cost_with_hover_on_the_boundary_takes_the_lambda_route(problems, monkeypatch):
    fast, reference = problems
    t = fast.plant.tilts_rad  # the mirrored design: equal inputs hold hover with no moment
    B = fast.effectiveness(t)
    u_hover = np.full(8, 1.0 / B[0].sum())
    assert np.max(np.abs(B @ u_hover - fast._origin)) < 1e-15
    limits = (u_hover, fast.plant.u_max)  # hover is the set's lowest corner: facets through it
    calls = []
    real = zt.ray_scale_hrep
    monkeypatch.setattr(zt, "ray_scale_hrep", lambda *a, **k: calls.append(1) or real(*a, **k))
    j_fast = fast.nominal_cost(t, limits)
    assert calls, "a facet through hover must send the compiled cost to the λ route"
    assert j_fast == reference.nominal_cost(t, limits) == INFEASIBLE_COST  # λ = 0 downwards: no finite margin


@needs_numba
def test_failure_costs_of_two_cases_of_one_rotor(problems, monkeypatch):
    """Rotor 0 off and rotor 0 stuck at ω = 400 rad/s: one effector twice, so each case needs its own fixed input."""
    fast, reference = problems
    plant = fast.plant
    stuck = plant.u_min.copy(), plant.u_max.copy()
    stuck[0][0] = stuck[1][0] = 400.0**2
    cases = [fast._failure_limits[0], stuck]
    for problem in (fast, reference):
        monkeypatch.setattr(problem, "_failure_limits", cases)
    t = plant.tilts_rad + 0.02
    costs = fast.failure_costs(t)
    np.testing.assert_allclose(costs, reference.failure_costs(t), rtol=1e-13, atol=0)
    assert costs[0] != costs[1]


@needs_numba
def test_the_compiled_routes_are_the_ones_taken(problems, monkeypatch):
    """With the compiled kernels, neither a FailureFacetTable nor the λ kernel is built for evtol8's designs."""
    fast, _ = problems
    t = fast.plant.tilts_rad + 0.03
    expected_nominal, expected_failures = fast.nominal_cost(t), fast.failure_costs(t)

    def refuse(*args, **kwargs):
        raise AssertionError("the λ route was taken")

    monkeypatch.setattr(fu.FailureFacetTable, "__init__", refuse)
    monkeypatch.setattr(zt, "ray_scale_hrep", refuse)
    assert fast.nominal_cost(t) == expected_nominal
    np.testing.assert_array_equal(fast.failure_costs(t), expected_failures)

"""Rotor failures (:mod:`alloc.controllability.failures`): failed, stuck and degraded limits by hand, the
failed sets, hover loss against qhull, the sweep worst first, its rows and reports field by field, the command.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import assert_message
from numpy.testing import assert_allclose

from alloc import AttainableMomentSet
from alloc._result import jsonable
from alloc.aircraft import effectiveness_matrix, hover_point, load_plant
from alloc.cli import main
from alloc.controllability.failures import Failure, analyse_failures, failed_ams, failed_limits, failure_combinations
from alloc.controllability.requirements import Requirements
from alloc.errors import InputError

EVTOL = load_plant("evtol8")
QUAD = load_plant("quad4")
FAST = Requirements(n_phi=3, n_theta=3, n_beta=(6, 6, 12))
#: The keys of one failure row (nominal or a case), in the order the reports write them.
ROW_KEYS = ["case", "rotors", "kind", "hover_possible", "hover_violation", "mean_margin", "min_margin", "failure_percent",
            "controllable", "disturbance_scale", "required_scale", "disturbance_points_outside", "acai", "hover_distance",
            "directional_controllable", "directional_min_margin", "grid_controllable", "verdict_reason"]


# ------------------------------------------------------------------------ failures and their limits
def test_labels_name_the_rotors_and_the_failure():
    assert Failure((0,)).label(EVTOL) == "P1 off"
    assert Failure((1, 2), "stuck", 300.0).label(EVTOL) == "P2+P3 stuck at 300 rad/s"
    assert Failure((3,), "degraded", 0.5).label(EVTOL) == "P4 at 50 % of omega_max^2"
    assert Failure((), "off").label(EVTOL) == "none off"
    assert (
        Failure((0, 3), "stuck", 612.5).label(QUAD)
        == "front-right+rear-right stuck at 612.5 rad/s"
    )


def test_failure_checks_and_their_messages():
    """Kinds, indices (0 .. n - 1), stuck ω in [ω_min, ω_max] and degraded fractions in [0, 1], bounds included."""
    for failure, parts in [
        (Failure((1,), "broken"), ("failure kind", "off, stuck, degraded", "'broken'")),
        (Failure((8,)), ("rotor index 8", "out of range", "8 rotors")),
        (Failure((-1,)), ("rotor index -1", "out of range", "8 rotors")),
        (Failure((0,), "stuck", 49.0), ("stuck rotor's omega", "[50.0, 1100.0] rad/s", "49.0")),
        (Failure((0,), "stuck", 1100.5), ("stuck rotor's omega", "[50.0, 1100.0] rad/s", "1100.5")),
        (Failure((0,), "degraded", -0.01), ("degraded rotor's remaining fraction", "[0, 1]", "-0.01")),
        (Failure((0,), "degraded", 1.01), ("degraded rotor's remaining fraction", "[0, 1]", "1.01")),
    ]:
        plant = QUAD if failure.kind == "stuck" else EVTOL
        with pytest.raises(InputError) as info:
            failed_limits(plant, failure)
        assert_message(info, *parts)
    # The bounds themselves are allowed.
    for value in (50.0, 1100.0):
        lo, hi = failed_limits(QUAD, Failure((2,), "stuck", value))
        assert lo[2] == hi[2] == value**2
    for value in (0.0, 1.0):
        failed_limits(EVTOL, Failure((2,), "degraded", value))


def test_failed_limits_by_hand():
    """quad4: u = ω² in [50², 1100²]; off: 0 for the failed rotors only; degraded 0.001: max(u_min, 0.001 u_max)."""
    lo0, hi0 = QUAD.u_min.copy(), QUAD.u_max.copy()
    lo, hi = failed_limits(QUAD, Failure((0, 2)))
    assert lo.tolist() == [0.0, 2500.0, 0.0, 2500.0]
    assert hi.tolist() == [0.0, 1100.0**2, 0.0, 1100.0**2]
    lo, hi = failed_limits(QUAD, Failure((1,), "degraded", 0.001))
    assert lo.tolist() == [2500.0] * 4
    assert hi.tolist() == [
        1100.0**2,
        2500.0,
        1100.0**2,
        1100.0**2,
    ]  # 0.001 * 1100² = 1210 < 2500
    lo, hi = failed_limits(QUAD, Failure((1,), "degraded", 0.25))
    assert hi.tolist() == [1100.0**2, 0.25 * 1100.0**2, 1100.0**2, 1100.0**2]
    lo, hi = failed_limits(QUAD, Failure((3,), "stuck", 600.0))
    assert lo.tolist() == [2500.0, 2500.0, 2500.0, 360000.0] and hi[3] == 360000.0
    # The plant's own limits are not touched.
    assert np.array_equal(QUAD.u_min, lo0) and np.array_equal(QUAD.u_max, hi0)


def test_stuck_and_degraded_limits():
    u_min, u_max = failed_limits(EVTOL, Failure((0, 5), "stuck", 300.0))
    assert u_min[0] == u_max[0] == u_min[5] == u_max[5] == 300.0**2
    u_min, u_max = failed_limits(EVTOL, Failure((1,), "degraded", 0.5))
    assert u_max[1] == 0.5 * 650.0**2 and u_max[0] == 650.0**2
    with pytest.raises(InputError, match=r"failure kind must be one of off, stuck, degraded"):
        failed_limits(EVTOL, Failure((1,), "broken"))
    with pytest.raises(InputError, match=r"failed rotor index 9 is out of range"):
        failed_limits(EVTOL, Failure((9,)))


def test_failure_combinations_in_order():
    singles = failure_combinations(EVTOL, 1, "degraded", 0.5)
    assert singles == [Failure((i,), "degraded", 0.5) for i in range(8)]
    both = failure_combinations(QUAD, 2, "stuck", 300.0)
    assert both == [Failure((i,), "stuck", 300.0) for i in range(4)] + [
        Failure(p, "stuck", 300.0)
        for p in [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
    ]
    assert failure_combinations(QUAD) == [Failure((i,), "off", 0.0) for i in range(4)]
    for order in (0, 3, "1"):
        with pytest.raises(InputError, match=rf"order must be 1 or 2; got {order!r}"):
            failure_combinations(QUAD, order)


# ----------------------------------------------------------------------------------- the failed set
def test_a_failed_rotors_column_is_gone_from_the_set():
    """Rotor j off: the AMS equals the AMS of B without column j (same vertices), origin still at hover."""
    channels = ("n_z", "p_dot", "q_dot", "r_dot")
    ams, violation = failed_ams(EVTOL, Failure((2,)), None, channels)
    assert violation == 0.0 and ams is not None
    B = effectiveness_matrix(EVTOL, None, channels)
    keep = [i for i in range(8) if i != 2]
    reference = AttainableMomentSet(B[:, keep], EVTOL.u_min[keep], EVTOL.u_max[keep], origin=hover_point(channels))
    assert ams.n_facets == reference.n_facets
    assert ams.volume == pytest.approx(reference.volume, rel=1e-12)
    d = np.random.default_rng(0).standard_normal((200, 4))
    from alloc import boundary_scale

    assert_allclose(boundary_scale(ams, d), boundary_scale(reference, d), rtol=1e-12)


def test_failed_ams_uses_the_tilts_it_is_given():
    """Untilted rotors with P1 off: the set of the other seven untilted columns (the same volume and support), not the
    plant file's tilts."""
    from alloc.aircraft import effectiveness_matrix, hover_point
    from alloc.controllability.failures import failed_ams
    from alloc.geometry import AttainableMomentSet

    channels = ("n_z", "p_dot", "r_dot")
    tilts = np.zeros(8)
    ams, violation = failed_ams(EVTOL, Failure((0,)), tilts, channels)
    B = effectiveness_matrix(EVTOL, tilts, channels)[:, 1:]
    ref = AttainableMomentSet(
        B, EVTOL.u_min[1:], EVTOL.u_max[1:], origin=hover_point(channels)
    )
    assert violation == 0.0
    assert_allclose(ams.volume, ref.volume, rtol=1e-12)
    d = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.3, -0.2]])
    assert_allclose(ams.support(d), ref.support(d), rtol=1e-12)
    tilted, _ = failed_ams(EVTOL, Failure((0,)), None, channels)
    assert (
        abs(tilted.volume / ref.volume - 1) > 1e-3
    )  # the plant's 5° tilts give another set


def test_hover_lost_is_said_plainly():
    """Losing three rotors on one side cannot be trimmed in roll: hover is reported lost with its distance."""
    ams, violation = failed_ams(EVTOL, Failure((0, 1, 2, 3)), None, ("n_z", "p_dot", "q_dot", "r_dot"))
    assert ams is None and violation > 0
    cases = analyse_failures(EVTOL, FAST, failures=[Failure((0, 1, 2, 3)), Failure((0,))]).cases
    assert cases[0].label == "P1+P2+P3+P4 off" and not cases[0].hover_possible
    assert cases[0].failure_percent == 100.0 and np.isnan(cases[0].min_margin)
    assert cases[0].required_scale == 0.0 and not cases[0].controllable
    assert cases[1].hover_possible


def test_hover_violation_is_the_distance_beyond_qhull_s_most_violated_facet():
    """evtol8 with P1..P4 off: the 4-D set of the other four rotors; hover's violation equals the largest
    n . h + b over qhull's facets of the 16 attainable corners (unit normals), to 1e-9 relative."""
    from scipy.spatial import ConvexHull

    from alloc.aircraft import effectiveness_matrix, hover_point
    from alloc.controllability.failures import failed_ams

    channels = ("n_z", "p_dot", "q_dot", "r_dot")
    ams, violation = failed_ams(EVTOL, Failure((0, 1, 2, 3)), None, channels)
    assert ams is None
    B = effectiveness_matrix(EVTOL, None, channels)[:, 4:]
    bits = (np.arange(16)[:, None] >> np.arange(4)[None, :]) & 1
    corners = (bits * EVTOL.u_max[4:]) @ B.T  # u_min = 0 for ω_min = 0
    eq = ConvexHull(corners).equations
    expected = float(np.max(eq[:, :4] @ hover_point(channels) + eq[:, 4]))
    assert expected > 0
    assert_allclose(violation, expected, rtol=1e-9)
    ams, violation = failed_ams(EVTOL, Failure((0,)), None, channels)
    assert ams is not None and violation == 0.0
    assert_allclose(ams.origin, hover_point(channels), rtol=0)


# ---------------------------------------------------------------------------------------- the sweep
def test_failure_sweep_is_worst_first_and_mirror_symmetric():
    analysis = analyse_failures(EVTOL, FAST, order=2)
    nominal, cases = analysis.nominal, analysis.cases
    assert len(cases) == 8 + 28
    # worst first by the exact measure: hover lost (largest violation first), then the required scale
    # (values tied within 1e-12 relative keep the case order, so neighbours are sorted to that tolerance)
    keys = [(c.hover_possible, c.required_scale if c.hover_possible else -c.hover_violation) for c in cases]
    for (h1, v1), (h2, v2) in zip(keys[:-1], keys[1:]):
        assert h1 < h2 or (h1 == h2 and v1 <= v2 + 1e-12 * max(abs(v1), abs(v2)))
    by_label = {c.label: c for c in cases}
    for i in range(4):  # P(i+1) and its mirror P(i+5) fail alike
        a, b = by_label[f"P{i + 1} off"], by_label[f"P{i + 5} off"]
        assert a.min_margin == pytest.approx(b.min_margin, rel=1e-9)
        assert a.required_scale == pytest.approx(b.required_scale, rel=1e-9)
        assert a.min_margin <= nominal.min_margin + 1e-12  # losing a rotor never helps
        assert a.required_scale <= nominal.exact.required_scale * (1 + 1e-12)
        assert not a.controllable
    assert failure_combinations(EVTOL, 1)[0] == Failure((0,))


def test_mirror_cases_are_listed_in_rotor_order_whatever_their_last_bits():
    """Tied cases (values within 1e-12 relative) keep the case order: P1 before P5 even when rounding makes P5 a
    hair worse; values that really differ still decide."""
    from types import SimpleNamespace

    from alloc.controllability.failures import _sorted_worst_first

    def case(label, scale, min_m, lost=False, violation=0.0):
        return SimpleNamespace(label=label, hover_possible=not lost, hover_violation=violation, required_scale=scale,
                               min_margin=min_m, mean_margin=0.5)

    eps = np.finfo(float).eps
    cases = [case("P1", 0.266 * (1 + 3 * eps), 0.06), case("P2", 0.41, 0.19), case("P5", 0.266, 0.06 * (1 - 5 * eps)),
             case("P3", 0.266 * (1 + 1e-9), 0.06), case("P4", 0.0, 0.0, lost=True, violation=2.0)]
    assert [c.label for c in _sorted_worst_first(cases)] == ["P4", "P1", "P5", "P3", "P2"]
    assert [c.label for c in _sorted_worst_first(cases[::-1])] == ["P4", "P5", "P1", "P3", "P2"]  # the given order decides ties
    analysis = analyse_failures(EVTOL, FAST, order=1)
    assert [c.label for c in analysis.cases] == [f"P{i} off" for i in (1, 5, 4, 8, 3, 7, 2, 6)]


def test_a_callers_list_of_failures_has_no_order_and_is_sorted_worst_first():
    """evtol8: P1 stuck at full speed keeps hover; P1..P4 off loses it (first); P2 degraded to 90 % is mild (last)."""
    req = FAST.with_(n_phi=2, n_theta=2)
    analysis = analyse_failures(
        EVTOL,
        req,
        failures=[
            Failure((1,), "degraded", 0.9),
            Failure((0, 1, 2, 3)),
            Failure((0,), "stuck", 650.0),
        ],
    )
    assert analysis.order is None
    labels = [c.label for c in analysis.cases]
    assert labels[0] == "P1+P2+P3+P4 off"
    assert set(labels[1:]) == {"P2 at 90 % of omega_max^2", "P1 stuck at 650 rad/s"}
    hovering = analysis.cases[1:]
    assert all(
        c.hover_possible and c.margin is not None and c.exact is not None
        for c in hovering
    )
    keys = [(c.required_scale, c.min_margin, c.mean_margin) for c in hovering]
    assert keys == sorted(keys)
    for c in hovering:
        assert (
            c.to_dict()["disturbance_points_outside"]
            == c.exact.disturbance_points_outside
        )
        assert c.to_dict()["hover_violation"] == 0.0 and c.hover_violation == 0.0


def test_analyse_failures_passes_tilts_requirements_map_and_progress_through():
    """Untilted evtol8 with P1 off and P2 stuck: each case's ACAI is that of its own failed set with the given tilts,
    the nominal analysis is that of the given requirements and tilts, the caller's map runs the cases and, without
    a map, progress counts them; a given nominal analysis is reused as it is."""
    from alloc.allocation.acai import acai
    from alloc.controllability.failures import failed_ams
    from alloc.controllability.rms import analyse

    req = FAST.with_(n_phi=2, n_theta=2)
    tilts = np.zeros(8)
    failures = [Failure((0,)), Failure((1,), "stuck", 400.0)]
    ticks: list[int] = []
    analysis = analyse_failures(
        EVTOL, req, failures=failures, tilts=tilts, progress=ticks.append
    )
    assert ticks == [1, 1]
    nominal = analyse(EVTOL, req, tilts=tilts)
    assert analysis.nominal.requirements == req
    assert (
        analysis.nominal.min_margin == nominal.min_margin
        and analysis.nominal.mean_margin == nominal.mean_margin
    )
    for case in analysis.cases:
        ams, _ = failed_ams(EVTOL, case.failure, tilts, analysis.nominal.channels)
        assert case.acai == acai(ams) and np.isfinite(case.acai)
        assert case.margin.shape == (nominal.n_directions,) and case.exact is not None
    tilted = analyse_failures(EVTOL, req, failures=failures)
    assert all(
        a.acai != b.acai
        for a, b in zip(
            sorted(analysis.cases, key=lambda c: c.label),
            sorted(tilted.cases, key=lambda c: c.label),
        )
    )
    calls: list[int] = []

    def my_map(fn, items):
        items = list(items)
        calls.append(len(items))
        return [fn(x) for x in items]

    again = analyse_failures(
        EVTOL, req, failures=failures, tilts=tilts, rms=nominal, map=my_map
    )
    assert calls == [2]
    assert again.nominal is nominal
    assert [c.acai for c in again.cases] == [c.acai for c in analysis.cases]


def test_failures_report_acai_and_hover_lost_on_a_plant_with_idle_rotors():
    """quad4 (ω_min > 0): one rotor off loses hover; ACAI is then minus the distance to the set, at least the facet violation."""
    quad = load_plant("quad4")
    req = FAST.with_(n_phi=2, n_theta=2)
    analysis = analyse_failures(quad, req, order=1)
    rows = analysis.rows()
    nominal = analysis.nominal
    assert rows[0]["acai"] == pytest.approx(float(np.min(nominal.ams.offsets)), rel=1e-12)  # inside: the smallest slack
    for case in analysis.cases:
        assert not case.hover_possible and case.hover_violation > 0
        assert case.acai < 0 and -case.acai >= case.hover_violation * (1 - 1e-12)
        assert case.required_scale == 0.0 and not case.controllable
    from alloc.cli._writers import dumps

    data = json.loads(dumps(analysis.to_dict()))
    assert data["cases"][0]["case"] == "nominal" and data["cases"][1]["mean_margin"] is None  # NaN written as null
    assert data["cases"][1]["acai"] == pytest.approx(analysis.cases[0].acai)


@pytest.fixture
def quad_analysis():
    """quad4 (ω_min = 50 rad/s), every single rotor off: hover is lost in each case (built per test, so that every
    test that reads it also runs the code)."""
    return analyse_failures(
        QUAD, FAST.with_(n_phi=2, n_theta=2)
    )  # the default order: single failures


def test_a_lost_hover_case_reports_zero_scales_and_no_margins(quad_analysis):
    assert quad_analysis.order == 1
    cases = quad_analysis.cases
    assert len(cases) == 4
    for case in cases:
        assert case.margin is None and case.exact is None
        assert (
            case.disturbance_scale == 0.0
            and case.required_scale == 0.0
            and case.controllable is False
        )
        assert case.stats.failure_percent == 100.0 and np.isnan(case.stats.mean_margin)
        row = case.to_dict()
        assert list(row) == ROW_KEYS
        assert row["hover_distance"] == -case.acai > 0 and row["directional_controllable"] is False
        assert (
            row["case"]
            == case.label
            == f"{QUAD.rotors[case.failure.rotors[0]].name} off"
        )
        assert row["rotors"] == list(case.failure.rotors) and row["kind"] == "off"
        assert (
            row["hover_possible"] is False
            and row["hover_violation"] == case.hover_violation > 0
        )
        assert (
            row["mean_margin"] is None  # undefined: null under the results' null policy
            and row["min_margin"] is None
            and row["failure_percent"] == 100.0
        )
        assert (
            row["controllable"] is False
            and row["disturbance_scale"] == 0.0
            and row["required_scale"] == 0.0
        )
        assert (
            row["disturbance_points_outside"] is None and row["acai"] == case.acai < 0
        )
    # Worst first: the largest violation first (violations tied within 1e-12 relative in rotor order).
    v = [c.hover_violation for c in cases]
    assert all(a >= b * (1 - 1e-12) for a, b in zip(v[:-1], v[1:]))
    tied = [c.failure.rotors for c in cases if abs(c.hover_violation - v[0]) <= 1e-12 * v[0]]
    assert tied == sorted(tied)


def test_rows_and_csv_of_an_analysis(quad_analysis):
    from alloc.allocation.acai import acai

    rows = quad_analysis.rows()
    nominal = quad_analysis.nominal
    first = rows[0]
    assert list(first) == ROW_KEYS
    # the certificate was not asked for: the nominal directional verdict is undecided, "not computed"
    assert first["directional_controllable"] is None and "not computed" in first["verdict_reason"]
    assert first["grid_controllable"] is nominal.grid_controllable and first["hover_distance"] == 0.0
    assert (
        first["case"],
        first["rotors"],
        first["kind"],
        first["hover_possible"],
        first["hover_violation"],
    ) == (
        "nominal",
        [],
        "none",
        True,
        0.0,
    )
    assert (
        first["mean_margin"] == nominal.mean_margin
        and first["min_margin"] == nominal.min_margin
    )
    assert first["controllable"] == nominal.exact.controllable
    assert first["required_scale"] == nominal.exact.required_scale
    assert first["disturbance_scale"] == nominal.exact.disturbance_scale
    assert (
        first["disturbance_points_outside"] == nominal.exact.disturbance_points_outside
    )
    assert first["acai"] == acai(nominal.ams)
    # The rows keep NaN where a lost hover leaves a margin undefined; the dictionaries write it as None.
    assert [jsonable(r) for r in rows[1:]] == [c.to_dict() for c in quad_analysis.cases]
    assert any(np.isnan(r["mean_margin"]) for r in rows[1:]) and any(c.to_dict()["mean_margin"] is None for c in quad_analysis.cases)
    data = quad_analysis.to_dict()
    assert list(data) == [
        "plant",
        "order",
        "channels",
        "n_directions",
        "requirements",
        "cases",
        "failure_percent_measure",
    ]
    assert "scaled channels" in data["failure_percent_measure"]
    assert (
        data["plant"] == "quad4"
        and data["order"] == 1
        and data["channels"] == list(nominal.channels)
    )
    assert data["n_directions"] == nominal.n_directions and data["cases"] == jsonable(rows)
    assert data["requirements"] == nominal.requirements.to_dict()
    csv = quad_analysis.csv_rows()
    assert csv[0] == [
        "case",
        "hover_possible",
        "hover_violation",
        "controllable",
        "required_scale",
        "disturbance_scale",
        "acai",
        "mean_margin",
        "min_margin",
        "failure_percent",
        "hover_distance",
        "directional_controllable",
        "directional_lower",
        "directional_upper",
        "grid_controllable",
    ]
    assert len(csv) == 1 + len(rows)
    for line, r in zip(csv[1:], rows):
        assert line[10:] == [repr(r["hover_distance"]), r["directional_controllable"], "", "", r["grid_controllable"]]
        line = line[:10]
        assert line == [
            r["case"],
            r["hover_possible"],
            repr(r["hover_violation"]),
            r["controllable"],
            repr(r["required_scale"]),
            repr(r["disturbance_scale"]),
            repr(r["acai"]),
            repr(r["mean_margin"]),
            repr(r["min_margin"]),
            repr(r["failure_percent"]),
        ]


# -------------------------------------------------------------------------------------- the command
def test_failures_command(tmp_path):
    out = tmp_path / "f"
    assert main(["failures", "--executor", "serial", "--no-directional", "--out", str(out)]) == 0
    data = json.loads((out / "failures.json").read_text())
    assert data["cases"][0]["case"] == "nominal" and len(data["cases"]) == 9
    assert (out / "failures.png").stat().st_size > 20_000

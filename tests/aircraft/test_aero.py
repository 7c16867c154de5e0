"""The aerodynamic build-up of evtol8 and its committed table: physics, consistency, files, speed.

Expected values are computed here from the plant geometry and the textbook
formulas (Helmbold slope, flat plate C_N90, cross-flow C_dc, friction C_f), not
read back from the model's parameters.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from conftest import assert_message, assert_table_metadata_matches, assert_tables_close
from numpy.testing import assert_allclose
from scipy.interpolate import make_interp_spline

from alloc.aircraft.aero import BuildUpModel, helmbold_lift_slope
from alloc.aircraft.plant import load_plant
from alloc.aircraft.tables import (
    DEFAULT_STEP_DEG,
    AeroTable,
    _periodic_cubic,
    build_table,
    load_table,
    write_table,
)
from alloc.errors import DataFileError, InputError

DATA = Path(__file__).resolve().parents[2] / "data" / "aero"
COMMAND = "alloc aero build --plant evtol8 --out data/aero"
C_F, C_N90, C_DC = 0.0074, 1.98, 1.2
ODD = [1, 3, 5]  # CY, Cl, Cn
EVEN = [0, 2, 4]  # CX, CZ, Cm


@pytest.fixture(scope="module")
def plant():
    return load_plant("evtol8")


@pytest.fixture(scope="module")
def model(plant):
    return BuildUpModel(plant)


@pytest.fixture(scope="module")
def table():
    return load_table(DATA / "evtol8.csv")


def grid(step_a: float, step_b: float, beta_max: float = 90.0) -> tuple[np.ndarray, np.ndarray]:
    a, b = np.meshgrid(np.arange(-180.0, 180.0 + 1e-9, step_a), np.arange(-beta_max, beta_max + 1e-9, step_b), indexing="ij")
    return np.radians(a.ravel()), np.radians(b.ravel())


def lift(c: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """C_L = -C_Z cos α + C_X sin α (β = 0)."""
    return -c[:, 2] * np.cos(alpha) + c[:, 0] * np.sin(alpha)


# ------------------------------------------------------------------ model physics
def test_mirror_symmetry(model):
    """Left-right symmetric airframe: C_Y, C_l, C_n odd in β; C_X, C_Z, C_m even (atol 1e-12)."""
    alpha, beta = grid(7.0, 6.5)
    alpha = np.concatenate([alpha, np.random.default_rng(3).uniform(-np.pi, np.pi, 500)])
    beta = np.concatenate([beta, np.random.default_rng(4).uniform(-np.pi / 2, np.pi / 2, 500)])
    plus, minus = model.coefficients(alpha, beta), model.coefficients(alpha, -beta)
    assert_allclose(plus[:, ODD], -minus[:, ODD], rtol=0, atol=1e-12, err_msg="CY, Cl, Cn must be odd in beta")
    assert_allclose(plus[:, EVEN], minus[:, EVEN], rtol=0, atol=1e-12, err_msg="CX, CZ, Cm must be even in beta")
    zero = model.coefficients(alpha, 0.0)
    assert_allclose(zero[:, ODD], 0.0, atol=1e-12, err_msg="no lateral force or moment without sideslip")


def test_model_continuous_and_periodic_across_180(model):
    """α = ±180° is one flow: values agree, and the second difference across the seam is O(h²) (C1)."""
    beta = np.radians(np.arange(-85.0, 86.0, 5.0))
    h = 1e-4
    left = model.coefficients(np.pi - h, beta)
    centre = model.coefficients(np.pi, beta)
    right = model.coefficients(-np.pi + h, beta)
    assert_allclose(model.coefficients(-np.pi, beta), centre, atol=1e-12)
    assert np.max(np.abs(left - centre)) < 1e-3
    assert np.max(np.abs(left - 2 * centre + right)) < 1e-6, "a kink across alpha = 180 deg"
    alpha = np.linspace(-np.pi, np.pi, 37)
    b = np.full_like(alpha, 0.3)
    for k in (-2, 1, 3):
        assert_allclose(model.coefficients(alpha + 2 * np.pi * k, b), model.coefficients(alpha, b), atol=1e-12)


def test_small_alpha_lift_slope(plant, model):
    """dC_L/dα at α = β = 0 is Σ a_i S_i / S_ref over the horizontal surfaces (Helmbold a), within 2 %."""
    aero = plant.aero
    a_wing = 2 * math.pi * (aero.wing.span_m**2 / aero.wing.area_m2) / (2 + math.sqrt((aero.wing.span_m**2 / aero.wing.area_m2) ** 2 + 4))
    ar_tail = aero.horizontal_tail.span_m**2 / aero.horizontal_tail.area_m2
    a_tail = 2 * math.pi * ar_tail / (2 + math.sqrt(ar_tail**2 + 4))
    assert_allclose([helmbold_lift_slope(11.781818181818181), helmbold_lift_slope(ar_tail)], [a_wing, a_tail], rtol=1e-12)
    expected = (a_wing * aero.wing.area_m2 + a_tail * aero.horizontal_tail.area_m2) / aero.area_m2  # ≈ 6.016 /rad
    h = 1e-7  # the bodies' cross flow |v_c| v_c adds O(h) to a central difference
    alpha = np.array([-h, h])
    slope = np.diff(lift(model.coefficients(alpha, 0.0), alpha))[0] / (2 * h)
    assert_allclose(slope, expected, rtol=0.02, err_msg=f"lift slope {slope} vs {expected}")
    # exactly: the axial friction (all of C_D0 but the fin's, whose friction follows the flow)
    # tilts with α and takes its share off the slope
    cd0 = -model.coefficients(0.0, 0.0)[0, 0]
    fin_friction = 2 * C_F * aero.vertical_tail.area_m2 / aero.area_m2
    assert_allclose(slope, expected - cd0 + fin_friction, rtol=1e-5)


def test_zero_alpha_drag(plant, model):
    """α = β = 0: C_X = -(2 C_f Σ S_surfaces + C_f Σ π d L) / S_ref, nothing else."""
    aero = plant.aero
    surfaces = aero.wing.area_m2 + aero.horizontal_tail.area_m2 + aero.vertical_tail.area_m2
    wetted = sum(math.pi * b.diameter_m * b.length_m for b in (aero.fuselage, *aero.booms))
    expected = -(2 * C_F * surfaces + C_F * wetted) / aero.area_m2
    c = model.coefficients(0.0, 0.0)[0]
    assert_allclose(c[0], expected, rtol=1e-12)
    assert_allclose(c[[1, 2, 3, 5]], 0.0, atol=1e-15)
    assert_allclose(model.coefficients(np.pi, 0.0)[0, 0], -expected, rtol=1e-12, err_msg="flow from behind pushes forward")


def test_flat_plate_at_90_deg(plant, model):
    """α = 90°, β = 0 (flow from below, V_B = (0, 0, V)): the aircraft is pushed up, C_Z < 0.

    C_Z = -(C_N90 (S_wing + S_htail) + C_dc Σ d L + 2 C_f S_vtail) / S_ref: the plates broadside,
    the bodies in pure cross flow, and the fin's friction (the flow runs along its span).
    """
    aero = plant.aero
    bodies = sum(b.diameter_m * b.length_m for b in (aero.fuselage, *aero.booms))
    expected = -(C_N90 * (aero.wing.area_m2 + aero.horizontal_tail.area_m2) + C_DC * bodies + 2 * C_F * aero.vertical_tail.area_m2) / aero.area_m2
    c = model.coefficients(np.radians([90.0, -90.0]), 0.0)
    assert_allclose(c[0, 2], expected, rtol=1e-9, err_msg="C_Z at alpha = 90 deg")
    assert_allclose(c[1, 2], -expected, rtol=1e-9, err_msg="C_Z at alpha = -90 deg")
    assert_allclose(c[:, [0, 1, 3, 5]], 0.0, atol=1e-12)
    assert expected == pytest.approx(-2.9874, abs=1e-4)
    assert c[0, 4] < 0, "the tail plate behind the CG pitches the nose down"


def test_vertical_tail_side_force_and_weathercock(plant, model):
    """β > 0 (wind from the right): C_Y < 0, C_n > 0; slopes from the fin's Helmbold slope.

    dC_Y/dβ = -(a_vt S_vt + 2 C_f (S_wing + S_htail)) / S_ref (fin lift plus spanwise friction),
    dC_n/dβ ≈ a_vt S_vt |x_vt| / (S_ref s) within 5 %; the fin above the CG rolls left (C_l < 0).
    """
    aero = plant.aero
    vt = aero.vertical_tail
    a_vt = helmbold_lift_slope(vt.span_m**2 / vt.area_m2)
    c = model.coefficients(0.0, np.radians([5.0, 20.0]))
    assert np.all(c[:, 1] < 0) and np.all(c[:, 5] > 0) and np.all(c[:, 3] < 0), c
    h = 1e-7  # the bodies' cross flow |v_c| v_c adds O(h) to a central difference
    d = np.diff(model.coefficients(0.0, np.array([-h, h])), axis=0)[0] / (2 * h)
    cy_beta = -(a_vt * vt.area_m2 + 2 * C_F * (aero.wing.area_m2 + aero.horizontal_tail.area_m2)) / aero.area_m2
    assert_allclose(d[1], cy_beta, rtol=1e-5)
    assert_allclose(d[5], a_vt * vt.area_m2 * abs(vt.position_m[0]) / (aero.area_m2 * aero.span_m), rtol=0.05)


def test_pitch_stability(plant, model):
    """dC_m/dα < 0 at α = 0 (tail behind the CG): Σ x_ac a S / (S_ref c̄) ≈ -2.24 /rad within 2 %."""
    aero = plant.aero
    w, t = aero.wing, aero.horizontal_tail
    expected = (
        w.position_m[0] * helmbold_lift_slope(w.span_m**2 / w.area_m2) * w.area_m2
        + t.position_m[0] * helmbold_lift_slope(t.span_m**2 / t.area_m2) * t.area_m2
    ) / (aero.area_m2 * aero.chord_m)
    h = 1e-5
    slope = np.diff(model.coefficients(np.array([-h, h]), 0.0)[:, 4])[0] / (2 * h)
    assert slope < 0
    assert_allclose(slope, expected, rtol=0.02)


def test_side_flow_is_alpha_independent(model):
    """β = ±90°: the flow is (0, ±V, 0) whatever α; the model's values do not depend on α (atol 1e-12)."""
    alpha = np.linspace(-np.pi, np.pi, 73)
    for sign in (1.0, -1.0):
        c = model.coefficients(alpha, sign * np.pi / 2)
        assert_allclose(c, np.broadcast_to(c[36], c.shape), rtol=0, atol=1e-12)
        assert sign * c[0, 1] < 0 and sign * c[0, 5] > 0


def test_model_rejects_bad_angles(model):
    with pytest.raises(InputError, match="beta_rad"):
        model.coefficients(0.0, 1.6)
    with pytest.raises(InputError, match="alpha_rad"):
        model.coefficients([0.0, np.nan], [0.0, 0.0])
    with pytest.raises(InputError, match="equal lengths"):
        model.coefficients([0.0, 0.1], [0.0, 0.1, 0.2])


def test_plant_without_aero_has_zero_coefficients():
    quad = load_plant("quad4")
    c = BuildUpModel(quad).coefficients(np.linspace(-3, 3, 7), 0.2)
    assert c.shape == (7, 6) and np.all(c == 0.0)
    assert np.all(build_table(quad, step_deg=15.0).values == 0.0)


# ------------------------------------------------------------------ table
def test_committed_table_matches_model(model, table):
    """Off-grid points: |table - model| < 1 % of each coefficient's range (measured 0.4 %, C_X at the stall)."""
    assert table.step_deg == (DEFAULT_STEP_DEG, DEFAULT_STEP_DEG)
    a_full, b_full = grid(1.0, 1.0)
    full = model.coefficients(a_full, b_full)
    span = full.max(axis=0) - full.min(axis=0)
    rng = np.random.default_rng(11)
    alpha = np.concatenate([rng.uniform(-np.pi, np.pi, 20000), np.radians(np.arange(-30.0, 30.0, 0.1))])
    beta = np.concatenate([rng.uniform(-np.pi / 2, np.pi / 2, 20000), np.zeros(600)])
    err = np.max(np.abs(table.coefficients(alpha, beta) - model.coefficients(alpha, beta)), axis=0)
    assert np.all(err < 0.01 * span), f"relative errors {err / span}"
    nodes = model.coefficients(*grid(DEFAULT_STEP_DEG, DEFAULT_STEP_DEG))
    assert_allclose(table.values.reshape(-1, 6), nodes, rtol=0, atol=1e-14, err_msg="table nodes are the model")


def test_table_periodic_and_smooth_across_180(table):
    """Table: values agree at α = ±180°, second difference across the seam O(h²) (C1), α + 360° k the same."""
    beta = np.radians(np.arange(-88.0, 89.0, 4.0))
    h = 1e-4
    left, centre, right = (table.coefficients(a, beta) for a in (np.pi - h, np.pi, -np.pi + h))
    assert_allclose(table.coefficients(-np.pi, beta), centre, atol=1e-12)
    assert np.max(np.abs(left - 2 * centre + right)) < 1e-6
    rng = np.random.default_rng(5)
    alpha, b = rng.uniform(-np.pi, np.pi, 200), rng.uniform(-np.pi / 2, np.pi / 2, 200)
    for k in (-3, -1, 1, 2):
        assert_allclose(table.coefficients(alpha + 2 * np.pi * k, b), table.coefficients(alpha, b), atol=1e-10)


def test_table_side_flow_and_symmetry(model, table):
    """Table at β = ±90°: α-independent and equal to the model (atol 1e-12); mirror symmetry kept (1e-10)."""
    alpha = np.linspace(-7.0, 7.0, 301)  # beyond ±π: wrapped
    for sign in (1.0, -1.0):
        c = table.coefficients(alpha, sign * np.pi / 2)
        assert_allclose(c, np.broadcast_to(model.coefficients(0.0, sign * np.pi / 2), c.shape), rtol=0, atol=1e-12)
    rng = np.random.default_rng(8)
    a, b = rng.uniform(-np.pi, np.pi, 1000), rng.uniform(-np.pi / 2, np.pi / 2, 1000)
    plus, minus = table.coefficients(a, b), table.coefficients(a, -b)
    assert_allclose(plus[:, ODD], -minus[:, ODD], atol=1e-10)
    assert_allclose(plus[:, EVEN], minus[:, EVEN], atol=1e-10)


def test_table_rejects_bad_angles(table):
    with pytest.raises(InputError, match="beta_rad"):
        table.coefficients(0.0, -np.pi / 2 - 1e-6)
    with pytest.raises(InputError, match="beta_rad"):
        table.coefficients(0.0, np.inf)
    with pytest.raises(InputError, match="alpha_rad"):
        table.coefficients(np.nan, 0.0)
    assert table.coefficients(0.0, np.pi / 2 + 1e-13).shape == (1, 6)  # rounding of asin(1) is clipped


def test_table_validates_its_grid_and_values():
    alpha, beta = np.linspace(-180, 180, 25), np.linspace(-90, 90, 13)
    values = np.zeros((25, 13, 6))
    AeroTable(alpha, beta, values)
    with pytest.raises(InputError, match="alpha_deg must be the regular grid"):
        AeroTable(np.linspace(-170, 180, 25), beta, values)
    with pytest.raises(InputError, match="shape"):
        AeroTable(alpha, beta, values[:, :, :5])
    bad = values.copy()
    bad[-1, 4, 2] = 1e-3
    with pytest.raises(InputError, match="periodic"):
        AeroTable(alpha, beta, bad)
    bad = values.copy()
    bad[3, -1, 0] = 1e-3
    with pytest.raises(InputError, match="must not depend on alpha"):
        AeroTable(alpha, beta, bad)


def test_periodic_cubic_is_scipys_periodic_spline():
    x = np.linspace(-180.0, 180.0, 49)
    y = np.random.default_rng(2).standard_normal((49, 4, 3))
    y[-1] = y[0]
    ref = make_interp_spline(x, y, k=3, bc_type="periodic")
    t, c = _periodic_cubic(x, y)
    assert_allclose(t, ref.t, atol=1e-12)
    assert_allclose(c, ref.c, atol=1e-12)


def test_build_table_rejects_bad_step(plant):
    for step in (0.0, -5.0, 7.0, float("nan"), 90.0):
        with pytest.raises(InputError, match="step_deg"):
            build_table(plant, step_deg=step)


# ------------------------------------------------------------------ files
def test_write_load_round_trip_is_exact(plant, model, tmp_path):
    built = build_table(plant, step_deg=10.0)
    write_table(built, tmp_path / "t.csv", tmp_path / "t.json", model_parameters=model.parameters, command="test")
    back = load_table(tmp_path / "t.csv")
    assert np.array_equal(back.values, built.values)
    assert np.array_equal(back.alpha_deg, built.alpha_deg) and np.array_equal(back.beta_deg, built.beta_deg)
    rng = np.random.default_rng(1)
    a, b = rng.uniform(-4, 4, 100), rng.uniform(-1.5, 1.5, 100)
    assert np.array_equal(back.coefficients(a, b), built.coefficients(a, b))
    # rows in any order read the same
    lines = (tmp_path / "t.csv").read_text().splitlines()
    (tmp_path / "s.csv").write_text("\n".join([lines[0]] + lines[:0:-1]) + "\n")
    assert np.array_equal(load_table(tmp_path / "s.csv").values, built.values)


def test_regenerating_gives_the_committed_table(plant, tmp_path):
    """``alloc aero build --plant evtol8 --out data/aero`` = build_table + write_table with the defaults: the committed grid and
    metadata exactly, the coefficients to TABLE_ULPS ulp of each column (their last bits are the platform's libm)."""
    write_table(
        build_table(plant),
        tmp_path / "evtol8.csv",
        tmp_path / "evtol8.json",
        model_parameters=BuildUpModel(plant).parameters,
        command=COMMAND,
    )
    assert_tables_close(tmp_path / "evtol8.csv", DATA / "evtol8.csv")
    assert_table_metadata_matches(tmp_path / "evtol8.json", DATA / "evtol8.json")
    again = tmp_path / "again"
    again.mkdir()
    write_table(build_table(plant), again / "evtol8.csv", again / "evtol8.json",
                model_parameters=BuildUpModel(plant).parameters, command=COMMAND)
    for name in ("evtol8.csv", "evtol8.json"):  # in one environment, the same table gives the same bytes
        assert (again / name).read_bytes() == (tmp_path / name).read_bytes(), name


def test_the_table_check_reports_the_first_rows_and_a_count(tmp_path):
    """A table off in its last digits fails with a count and the first rows, at once (no whole-file diff)."""
    lines = (DATA / "evtol8.csv").read_text().splitlines()
    for i in (2, 500, 9000):
        fields = lines[i].split(",")
        fields[2] = repr(float(fields[2]) + 1e-6)
        lines[i] = ",".join(fields)
    (tmp_path / "off.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(AssertionError) as info:
        assert_tables_close(tmp_path / "off.csv", DATA / "evtol8.csv")
    assert_message(info, "3 of 10585 rows", "32 ulp")
    assert "line 3:" in str(info.value) and "line 9001:" in str(info.value)
    assert_tables_close(DATA / "evtol8.csv", DATA / "evtol8.csv")


def test_json_names_model_parameters_and_command():
    import hashlib
    import json

    meta = json.loads((DATA / "evtol8.json").read_text())
    assert meta["command"] == COMMAND
    assert meta["model"] == "alloc.aircraft.aero.BuildUpModel"
    assert meta["csv_sha256"] == hashlib.sha256((DATA / "evtol8.csv").read_bytes()).hexdigest()
    params = meta["model_parameters"]
    assert params["constants"]["flat_plate_normal_force_coefficient_90"] == C_N90
    assert [c["name"] for c in params["components"]] == [
        "wing_left", "wing_right", "horizontal_tail", "vertical_tail", "fuselage", "boom_1", "boom_2"
    ]
    assert params["components"][0]["aerodynamic_centre_m"] == [0.05, -0.9, -0.1]


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda lines: ["alpha,beta,CX,CY,CZ,Cl,Cm,Cn"] + lines[1:], "header"),
        (lambda lines: lines[:5] + lines[6:], "missing"),
        (lambda lines: lines + [lines[7]], "appears 2 times"),
        (lambda lines: lines[:3] + [lines[3].replace(",", ",x", 1)] + lines[4:], "numbers"),
        (lambda lines: lines[:3] + [lines[3] + ",1.0"] + lines[4:], "fields"),
        (lambda lines: lines[:3] + [lines[3].rsplit(",", 1)[0] + ",nan"] + lines[4:], "finite"),
        (lambda lines: [lines[0]] + [ln for ln in lines[1:] if not ln.startswith("180.0,")], "alpha_deg"),
    ],
)
def test_load_table_rejects_malformed_files(plant, tmp_path, edit, message):
    built = build_table(plant, step_deg=15.0)
    write_table(built, tmp_path / "t.csv", tmp_path / "t.json", model_parameters={}, command="test")
    lines = (tmp_path / "t.csv").read_text().splitlines()
    (tmp_path / "bad.csv").write_text("\n".join(edit(lines)) + "\n")
    with pytest.raises(DataFileError, match=message):
        load_table(tmp_path / "bad.csv")


def test_load_table_missing_file(tmp_path):
    with pytest.raises(DataFileError, match="does not exist"):
        load_table(tmp_path / "nope.csv")

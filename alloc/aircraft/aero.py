"""Full-envelope aerodynamic build-up of an airframe: coefficients for every α and β.

No wind-tunnel data exists for the vehicles of alloc, so their aerodynamics
are built from components, the way Selig (2010, "Modeling full-envelope
aerodynamics of small UAVs in realtime") and NASA's GUAM lift+cruise model do.
The model holds for every α in [-π, π] (and any real α, periodically) and every
β in [-π/2, π/2].

Conventions
-----------
- Body axes forward-right-down about the CG.  The air velocity of the aircraft
  in body axes is ``V_B = V (cos α cos β, sin β, sin α cos β)``, so
  ``α = atan2(w, u)`` and ``β = asin(v / V)``; positive β is wind from the right.
- Coefficients are body-axis forces and moments about the CG with the paper's
  normalisation (Söpper et al. 2021, eq. 3-4):
  ``F = q S_ref (C_X, C_Y, C_Z)`` and ``M = q S_ref (s C_l, c̄ C_m, s C_n)``,
  ``q = ½ ρ V²``; ``S_ref``, ``s``, ``c̄`` are ``plant.aero.area_m2``,
  ``span_m``, ``chord_m``.
- Drag opposes the air velocity of the aircraft: at α = β = 0 ``C_X < 0``, at
  α = 180° ``C_X > 0``.  Flow from below (α = 90°) pushes the aircraft up:
  ``C_Z < 0``.  Wind from the right (β > 0) pushes it left (``C_Y < 0``) and,
  with the fin behind the CG, yaws the nose into the wind (``C_n > 0``).

Components
----------
Lifting surfaces (the two wing halves at ``y = ±span/4``, horizontal tail,
vertical tail).  Each has a chord axis (body x), a normal (body z for the wing
and the horizontal tail, body y for the vertical tail) and a span axis.  Only
the flow in its chord-normal plane makes pressure forces (independence
principle): with the unit air velocity ``v`` split into chordwise ``u_c``,
normal ``u_n`` and spanwise ``u_s`` parts, the local angle of attack is
``α_l = atan2(u_n, u_c)`` and the local dynamic pressure ``q (u_c² + u_n²)``.
So the wing sees ``α_l = α`` at ``q cos²β``, the vertical tail sees
``α_l = atan2(sin β, cos α cos β)``.  In that plane

- attached flow (weight ``w``): ``C_L = a sin α_l cos α_l`` with the
  Helmbold/DATCOM finite-wing slope ``a = 2π A / (2 + sqrt(A² + 4))`` and
  induced drag ``C_L² / (π e A)``, both in forward flow (near α_l = 0) and in
  reverse flow (near α_l = ±180°, trailing edge first, earlier stall);
- separated flow (``1 - w``): the flat plate, normal force
  ``C_N = C_N90 sin α_l`` along the surface normal;
- ``w`` is a product of two logistic steps, half-way at the stall angle, so
  the blend is smooth (C-infinity) through stall;
- the pressure force acts at the centre of pressure ``x_cp/c = 0.5 - 0.25 cos α_l``
  from the leading edge (quarter chord in attached flow, mid-chord at 90°,
  three-quarter chord in reverse flow); ``position_m`` is the quarter-chord
  aerodynamic centre;
- skin friction ``C_D0 = 2 C_f`` (both sides wetted) acts at the aerodynamic
  centre and opposes the flow tangential to the surface (chordwise and spanwise):
  ``F = -q S C_D0 |v_t| v_t``.

Slender bodies (fuselage, booms) along body x, at their centre:
Jorgensen-type cross-flow drag ``F = -q C_dc d L |v_c| v_c`` with the cross-flow
part ``v_c = (0, v_y, v_z)`` of the unit velocity (``|v_c| = sin`` of the angle
between flow and body axis), plus axial friction ``-q C_f π d L |u| u`` along x.

Not modelled: camber and incidence (symmetric sections), downwash and
sidewash at the tails, fuselage potential (Munk) moment, propeller slipstream
and rotor-airframe interference, rate derivatives.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import expit

from ..errors import InputError
from .plant_model import Body, LiftingSurface, Plant

__all__ = [
    "CROSSFLOW_DRAG_COEFFICIENT",
    "DESCRIPTIVE_PARAMETERS",
    "NORMAL_FORCE_COEFFICIENT_90",
    "OSWALD_EFFICIENCY",
    "SKIN_FRICTION_COEFFICIENT",
    "STALL_BLEND_WIDTH_DEG",
    "STALL_DEG",
    "BuildUpModel",
    "coefficient_parameters",
    "helmbold_lift_slope",
    "validate_flow_angles",
]

#: Turbulent flat-plate skin-friction coefficient per wetted side (0.074 Re^-0.2 at Re ≈ 1e5).
SKIN_FRICTION_COEFFICIENT = 0.0074
#: Normal-force coefficient of a flat plate broadside to the flow (Hoerner, high aspect ratio).
NORMAL_FORCE_COEFFICIENT_90 = 1.98
#: Cross-flow drag coefficient of a circular cylinder (subcritical), per projected area d L.
CROSSFLOW_DRAG_COEFFICIENT = 1.2
#: Span efficiency of the induced drag in attached flow.
OSWALD_EFFICIENCY = 0.8
#: Width of the logistic stall blend [deg]: the attached-flow weight falls from 0.73 to 0.27
#: between ``stall - width`` and ``stall + width``.
STALL_BLEND_WIDTH_DEG = 2.0
#: Stall angles per surface role (forward flow, reverse flow) [deg], half-way points of the blend.
#: Chosen (no data): high-aspect-ratio wing 14°, the lower-aspect-ratio tails stall later;
#: in reverse flow the sharp trailing edge leads and the flow separates earlier.
STALL_DEG = {
    "wing": (14.0, 8.0),
    "horizontal_tail": (16.0, 10.0),
    "vertical_tail": (22.0, 14.0),
}

#: Keys of :attr:`BuildUpModel.parameters` that describe but do not determine the coefficients:
#: the plant's name, the prose description, the formulas as text and the note of a plant without
#: ``[aero]``.  Everything else (model and version, reference lengths, constants, components) does.
DESCRIPTIVE_PARAMETERS = ("plant", "description", "formulas", "note")

_X = np.array([1.0, 0.0, 0.0])
_Y = np.array([0.0, 1.0, 0.0])
_Z = np.array([0.0, 0.0, 1.0])


def helmbold_lift_slope(aspect_ratio: float) -> float:
    """Finite-wing lift-curve slope ``a = 2π A / (2 + sqrt(A² + 4))`` [1/rad] (Helmbold, DATCOM).

    Parameters
    ----------
    aspect_ratio : float
        Aspect ratio ``A = span² / area`` of the surface [-], positive.

    Returns
    -------
    float
        The slope ``dC_L/dα`` [1/rad]; tends to 2π as A grows and to πA/2 as A → 0.
    """
    return 2.0 * math.pi * aspect_ratio / (2.0 + math.sqrt(aspect_ratio**2 + 4.0))


def validate_flow_angles(alpha_rad: object, beta_rad: object) -> tuple[np.ndarray, np.ndarray]:
    """Check and broadcast angles of attack and sideslip.

    Parameters
    ----------
    alpha_rad : array_like, shape (n,) or scalar
        Angle of attack [rad]; any finite real (the coefficients are 2π-periodic in α).
    beta_rad : array_like, shape (n,) or scalar
        Sideslip [rad] in [-π/2, π/2] (values within 1e-12 outside are clipped).

    Returns
    -------
    alpha, beta : ndarray, shape (n,)
        Float arrays of the broadcast common length (a scalar gives n = 1).

    Raises
    ------
    InputError
        An argument that is not numeric, has more than one dimension, holds
        NaN or infinity, lengths that do not broadcast, or β out of range.
    """
    out = []
    for name, value in (("alpha_rad", alpha_rad), ("beta_rad", beta_rad)):
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"{name} must be numeric; got {type(value).__name__}") from None
        if arr.ndim > 1:
            raise InputError(f"{name} must be a scalar or a 1-D array; got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise InputError(f"{name} must be finite; got {arr[~np.isfinite(arr)][0]!r}")
        out.append(np.atleast_1d(arr))
    alpha, beta = out
    if alpha.size != beta.size and alpha.size != 1 and beta.size != 1:
        raise InputError(f"alpha_rad and beta_rad must have equal lengths; got {alpha.size} and {beta.size}")
    half_pi = 0.5 * math.pi
    if beta.size and np.max(np.abs(beta)) > half_pi + 1e-12:
        bad = beta[np.argmax(np.abs(beta))]
        raise InputError(f"beta_rad must lie in [-pi/2, pi/2] (sideslip); got {bad!r} rad ({math.degrees(bad):.6g} deg)")
    alpha, beta = np.broadcast_arrays(alpha, np.clip(beta, -half_pi, half_pi))
    return alpha.astype(float, copy=True), beta.astype(float, copy=True)


def _logistic_window(x: np.ndarray, half_width: float, blend: float) -> np.ndarray:
    """Smooth even window: 1 at x = 0, 0.5 at |x| = half_width, falling over ``blend`` [rad]."""
    peak = expit(half_width / blend) ** 2
    return expit((half_width - x) / blend) * expit((half_width + x) / blend) / peak


@dataclass(frozen=True)
class _Surface:
    """A lifting surface of the build-up; vectors in body axes, lengths in m."""

    name: str
    role: str
    area_m2: float
    span_m: float
    chord_m: float
    aspect_ratio: float
    position_m: np.ndarray
    normal: np.ndarray
    span_axis: np.ndarray
    lift_slope: float
    stall_rad: float
    stall_reverse_rad: float

    def forces(self, v: np.ndarray, constants: _Constants) -> tuple[np.ndarray, np.ndarray]:
        """Force [m², per q] and moment about the CG [m³, per q], shape (n, 3) each."""
        u_c = v[:, 0]
        u_n = v @ self.normal
        u_s = v @ self.span_axis
        in_plane = u_c**2 + u_n**2
        alpha_l = np.arctan2(u_n, u_c)
        s, c = np.sin(alpha_l), np.cos(alpha_l)
        reverse = np.mod(alpha_l, 2.0 * math.pi) - math.pi  # incidence measured from the reverse chord
        w = _logistic_window(alpha_l, self.stall_rad, constants.blend_rad)
        w = w + _logistic_window(reverse, self.stall_reverse_rad, constants.blend_rad)
        c_l_attached = self.lift_slope * s * c
        c_n90 = constants.normal_force_90
        c_lift = w * c_l_attached + (1.0 - w) * c_n90 * s * c
        c_drag = w * c_l_attached**2 / (math.pi * constants.oswald * self.aspect_ratio) + (1.0 - w) * c_n90 * s * s
        # lift along (sin α_l) ĉ - (cos α_l) n̂, drag along -(cos α_l ĉ + sin α_l n̂)
        scale = self.area_m2 * in_plane
        f_chord = scale * (c_lift * s - c_drag * c)
        f_normal = scale * (-c_lift * c - c_drag * s)
        f_pressure = f_chord[:, None] * _X + f_normal[:, None] * self.normal
        tangential = np.sqrt(u_c**2 + u_s**2)
        friction = -constants.surface_cd0 * self.area_m2 * tangential
        f_friction = (friction * u_c)[:, None] * _X + (friction * u_s)[:, None] * self.span_axis
        r_cp = self.position_m - (0.25 * self.chord_m * (1.0 - c))[:, None] * _X
        moment = np.cross(r_cp, f_pressure) + np.cross(self.position_m, f_friction)
        return f_pressure + f_friction, moment

    def parameters(self) -> dict:
        return {
            "name": self.name,
            "kind": "lifting_surface",
            "area_m2": self.area_m2,
            "span_m": self.span_m,
            "chord_m": self.chord_m,
            "aspect_ratio": self.aspect_ratio,
            "aerodynamic_centre_m": [float(x) for x in self.position_m],
            "chord_axis": [float(x) for x in _X],
            "normal_axis": [float(x) for x in self.normal],
            "span_axis": [float(x) for x in self.span_axis],
            "lift_slope_per_rad": self.lift_slope,
            "stall_deg": math.degrees(self.stall_rad),
            "stall_reverse_deg": math.degrees(self.stall_reverse_rad),
        }


@dataclass(frozen=True)
class _Body:
    """A slender body along body x; centre in body axes [m]."""

    name: str
    length_m: float
    diameter_m: float
    position_m: np.ndarray

    def forces(self, v: np.ndarray, constants: _Constants) -> tuple[np.ndarray, np.ndarray]:
        """Force [m², per q] and moment about the CG [m³, per q], shape (n, 3) each."""
        u = v[:, 0]
        cross = v.copy()
        cross[:, 0] = 0.0
        cross_speed = np.sqrt(cross[:, 1] ** 2 + cross[:, 2] ** 2)
        force = -constants.crossflow * self.diameter_m * self.length_m * cross_speed[:, None] * cross
        force[:, 0] = -constants.skin_friction * math.pi * self.diameter_m * self.length_m * np.abs(u) * u
        return force, np.cross(self.position_m, force)

    def parameters(self) -> dict:
        return {
            "name": self.name,
            "kind": "slender_body",
            "length_m": self.length_m,
            "diameter_m": self.diameter_m,
            "centre_m": [float(x) for x in self.position_m],
            "axis": [float(x) for x in _X],
        }


@dataclass(frozen=True)
class _Constants:
    skin_friction: float
    surface_cd0: float
    normal_force_90: float
    crossflow: float
    oswald: float
    blend_rad: float


def coefficient_parameters(parameters: dict) -> dict:
    """The part of a model's parameters that determines its coefficients: no name, no prose.

    Two plants whose :attr:`BuildUpModel.parameters` give equal results here
    have bitwise equal coefficients at every (α, β): :meth:`BuildUpModel.coefficients`
    uses only the reference lengths, the constants and the components'
    values listed in the parameters (each component in order, since the sum
    over components is taken in that order).

    Parameters
    ----------
    parameters : dict
        :attr:`BuildUpModel.parameters` (or the ``model_parameters`` of a table's JSON).

    Returns
    -------
    dict
        A shallow copy without the keys of :data:`DESCRIPTIVE_PARAMETERS`
        (the plant's name, the description, the formulas as text, the note).

    Raises
    ------
    InputError
        ``parameters`` is not a dict.

    Examples
    --------
    >>> from alloc.aircraft.plant import load_plant
    >>> sorted(coefficient_parameters(BuildUpModel(load_plant("evtol8")).parameters))
    ['components', 'constants', 'model', 'reference', 'version']
    """
    if not isinstance(parameters, dict):
        raise InputError(f"parameters must be a dict; got {type(parameters).__name__}")
    return {key: value for key, value in parameters.items() if key not in DESCRIPTIVE_PARAMETERS}


class BuildUpModel:
    """The component build-up aerodynamics of one plant (see the module docstring).

    Parameters
    ----------
    plant : Plant
        The aircraft.  A plant without ``aero`` (e.g. ``quad4``) has no
        airframe aerodynamics: every coefficient is zero.

    Attributes
    ----------
    plant_name : str
    parameters : dict
        The model's parameters (constants, and per component its geometry,
        lift slope and stall angles), JSON-serialisable; written beside a table.
        Everything the coefficients depend on is in it; :func:`coefficient_parameters`
        drops the rest (the plant's name and the prose).  Change ``version``
        whenever the coefficients of the same parameters change.

    Examples
    --------
    >>> from alloc.aircraft.plant import load_plant
    >>> model = BuildUpModel(load_plant("evtol8"))
    >>> model.coefficients([0.0, 0.1], [0.0, 0.0]).shape
    (2, 6)
    """

    def __init__(self, plant: Plant) -> None:
        self.plant_name = plant.name
        self._constants = _Constants(
            skin_friction=SKIN_FRICTION_COEFFICIENT,
            surface_cd0=2.0 * SKIN_FRICTION_COEFFICIENT,
            normal_force_90=NORMAL_FORCE_COEFFICIENT_90,
            crossflow=CROSSFLOW_DRAG_COEFFICIENT,
            oswald=OSWALD_EFFICIENCY,
            blend_rad=math.radians(STALL_BLEND_WIDTH_DEG),
        )
        aero = plant.aero
        self._components: list[_Surface | _Body] = []
        if aero is None:
            self._reference = None
        else:
            self._reference = (aero.area_m2, aero.span_m, aero.chord_m)
            if aero.wing is not None:
                wing = aero.wing
                half_area = 0.5 * wing.area_m2
                ratio = wing.span_m**2 / wing.area_m2
                for side, name in ((-1.0, "wing_left"), (1.0, "wing_right")):
                    position = wing.position_m + np.array([0.0, side * 0.25 * wing.span_m, 0.0])
                    self._components.append(
                        self._surface(name, "wing", half_area, 0.5 * wing.span_m, wing.chord_m, ratio, position, _Z, _Y)
                    )
            if aero.horizontal_tail is not None:
                self._components.append(self._from_surface("horizontal_tail", aero.horizontal_tail, _Z, _Y))
            if aero.vertical_tail is not None:
                # normal +y; span axis -z (up), so (chord, normal, span) is right-handed
                self._components.append(self._from_surface("vertical_tail", aero.vertical_tail, _Y, -_Z))
            if aero.fuselage is not None:
                self._components.append(self._from_body("fuselage", aero.fuselage))
            for i, boom in enumerate(aero.booms):
                self._components.append(self._from_body(f"boom_{i + 1}", boom))
        self.parameters = self._parameters()

    @staticmethod
    def _surface(
        name: str,
        role: str,
        area: float,
        span: float,
        chord: float,
        aspect_ratio: float,
        position: np.ndarray,
        normal: np.ndarray,
        span_axis: np.ndarray,
    ) -> _Surface:
        stall, stall_reverse = STALL_DEG[role]
        return _Surface(
            name,
            role,
            float(area),
            float(span),
            float(chord),
            float(aspect_ratio),
            np.array(position, dtype=float),
            normal,
            span_axis,
            helmbold_lift_slope(aspect_ratio),
            math.radians(stall),
            math.radians(stall_reverse),
        )

    def _from_surface(self, role: str, surface: LiftingSurface, normal: np.ndarray, span_axis: np.ndarray) -> _Surface:
        ratio = surface.span_m**2 / surface.area_m2
        return self._surface(
            role, role, surface.area_m2, surface.span_m, surface.chord_m, ratio, surface.position_m, normal, span_axis
        )

    @staticmethod
    def _from_body(name: str, body: Body) -> _Body:
        return _Body(name, float(body.length_m), float(body.diameter_m), np.array(body.position_m, dtype=float))

    def _parameters(self) -> dict:
        k = self._constants
        out: dict = {
            "model": "alloc.aircraft.aero.BuildUpModel",
            "version": 1,
            "plant": self.plant_name,
            "description": (
                "component build-up (Selig 2010 / NASA GUAM style): lifting surfaces with Helmbold "
                "finite-wing slope blended through stall into a flat plate, slender bodies with "
                "Jorgensen cross-flow drag, skin friction; forces at their own centres, summed about the CG"
            ),
        }
        if self._reference is None:
            out["reference"] = None
            out["note"] = "plant has no [aero] table: no airframe aerodynamics, all coefficients are zero"
        else:
            area, span, chord = self._reference
            out["reference"] = {"area_m2": area, "span_m": span, "chord_m": chord}
        out["constants"] = {
            "skin_friction_coefficient": k.skin_friction,
            "surface_zero_lift_drag_coefficient": k.surface_cd0,
            "flat_plate_normal_force_coefficient_90": k.normal_force_90,
            "crossflow_drag_coefficient": k.crossflow,
            "oswald_efficiency": k.oswald,
            "stall_blend_width_deg": STALL_BLEND_WIDTH_DEG,
        }
        out["formulas"] = {
            "lift_slope": "a = 2 pi A / (2 + sqrt(A^2 + 4))",
            "surface_local_flow": "alpha_l = atan2(v.normal, v.chord), dynamic pressure q (v.chord^2 + v.normal^2)",
            "attached": "C_L = a sin(alpha_l) cos(alpha_l), C_D = C_L^2 / (pi e A)",
            "separated": "C_N = C_N90 sin(alpha_l) along the normal",
            "blend": "w = window(alpha_l; stall) + window(alpha_l - pi; stall_reverse), "
            "window(x; x0) = expit((x0 - x)/width) expit((x0 + x)/width) / expit(x0/width)^2",
            "centre_of_pressure": "x_cp / c = 0.5 - 0.25 cos(alpha_l) from the leading edge (position_m = quarter chord)",
            "surface_friction": "F = -q S 2 C_f |v_t| v_t, v_t = velocity tangential to the surface",
            "body_crossflow": "F = -q C_dc d L |v_c| v_c, v_c = velocity normal to the body axis",
            "body_friction": "F_x = -q C_f pi d L |u| u",
            "coefficients": "F = q S_ref (C_X, C_Y, C_Z), M = q S_ref (s C_l, cbar C_m, s C_n), body axes about the CG",
            "flow": "V_B = V (cos alpha cos beta, sin beta, sin alpha cos beta)",
        }
        out["components"] = [comp.parameters() for comp in self._components]
        return out

    def coefficients(self, alpha_rad: np.ndarray, beta_rad: np.ndarray) -> np.ndarray:
        """Body-axis force and moment coefficients about the CG.

        Parameters
        ----------
        alpha_rad : array_like, shape (n,) or scalar
            Angle of attack [rad], any finite real (2π-periodic).
        beta_rad : array_like, shape (n,) or scalar
            Sideslip [rad] in [-π/2, π/2].  α and β broadcast against each other.

        Returns
        -------
        ndarray, shape (n, 6)
            ``C_X, C_Y, C_Z, C_l, C_m, C_n``: ``F = q S_ref (C_X, C_Y, C_Z)``,
            ``M = q S_ref (s C_l, c̄ C_m, s C_n)`` in body axes (forward-right-down).
            All zero for a plant without aerodynamics.

        Raises
        ------
        InputError
            Non-finite angles, β outside [-π/2, π/2], or lengths that differ.
        """
        alpha, beta = validate_flow_angles(alpha_rad, beta_rad)
        n = alpha.size
        if self._reference is None:
            return np.zeros((n, 6))
        cb = np.cos(beta)
        v = np.stack([np.cos(alpha) * cb, np.sin(beta), np.sin(alpha) * cb], axis=1)
        force = np.zeros((n, 3))
        moment = np.zeros((n, 3))
        for comp in self._components:
            f, m = comp.forces(v, self._constants)
            force += f
            moment += m
        area, span, chord = self._reference
        out = np.empty((n, 6))
        out[:, :3] = force / area
        out[:, 3:] = moment / (area * np.array([span, chord, span]))
        return out

"""The plant as alloc computes with it: the aircraft's mass, rotors and aerodynamic build-up, SI units.

:class:`Plant` and its parts (:class:`Rotor`, :class:`LiftingSurface`,
:class:`Body`, :class:`Aero`) are frozen dataclasses; a plant file
(:mod:`alloc.aircraft.plant`) is read into them and checked there.  Body axes
are forward-right-down about the centre of gravity; angles are radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..errors import InputError
from .frames import cross_rows

__all__ = ["Aero", "Body", "LiftingSurface", "Plant", "Rotor", "RotorArrays", "inertia_tensor"]


@dataclass(frozen=True)
class Rotor:
    """One propulsive unit.

    Attributes
    ----------
    name : str
    position_m : ndarray, shape (3,)
        Hub position relative to the CG, body axes [m].
    thrust_axis : ndarray, shape (3,)
        Unit thrust direction before tilt (e.g. (0, 0, -1), up).
    tilt_axis : ndarray, shape (3,)
        Unit axis the rotor tilts about (right-hand rule).
    tilt_rad : float
        Tilt of the file's preliminary design [rad].
    spin : int
        +1: turns right-handed about its thrust direction, so the reaction
        torque on the airframe is ``-N * thrust direction``; -1: the opposite.
    """

    name: str
    position_m: np.ndarray
    thrust_axis: np.ndarray
    tilt_axis: np.ndarray
    tilt_rad: float
    spin: int


@dataclass(frozen=True)
class LiftingSurface:
    """A wing or tail surface: planform area, span, mean chord, aerodynamic centre.

    Attributes
    ----------
    area_m2 : float
        Planform area [m²], positive.
    span_m : float
        Span [m], positive (for the vertical tail: its height).
    chord_m : float
        Mean chord [m], positive (a tail without ``chord_m`` in the file gets
        ``area_m2 / span_m``).
    position_m : ndarray, shape (3,)
        Quarter-chord aerodynamic centre relative to the CG, body axes [m]
        (for the wing: of the whole wing, on its plane of symmetry).
    """

    area_m2: float
    span_m: float
    chord_m: float
    position_m: np.ndarray


@dataclass(frozen=True)
class Body:
    """A slender body (fuselage, boom) along body x: length, diameter, centre.

    Attributes
    ----------
    length_m : float
        Length along body x [m], positive.
    diameter_m : float
        Diameter [m], positive.
    position_m : ndarray, shape (3,)
        Centre of the body relative to the CG, body axes [m].
    """

    length_m: float
    diameter_m: float
    position_m: np.ndarray


@dataclass(frozen=True)
class Aero:
    """Aerodynamic description of the airframe (reference values and components).

    Attributes
    ----------
    area_m2 : float
        Reference area ``S_ref`` of the coefficients [m²] (``[aero.reference]``).
    span_m : float
        Reference span ``s`` (normalises C_l and C_n) [m].
    chord_m : float
        Reference chord ``c̄`` (normalises C_m) [m].
    wing : LiftingSurface or None
        The wing (modelled as two halves at ``y = ±span/4``); None if absent.
    horizontal_tail : LiftingSurface or None
        The horizontal tail; None if absent.
    vertical_tail : LiftingSurface or None
        The vertical tail (its span is its height); None if absent.
    fuselage : Body or None
        The fuselage; None if absent.
    booms : tuple of Body
        The booms (``[[aero.booms]]``), possibly empty.
    """

    area_m2: float
    span_m: float
    chord_m: float
    wing: LiftingSurface | None
    horizontal_tail: LiftingSurface | None
    vertical_tail: LiftingSurface | None
    fuselage: Body | None
    booms: tuple[Body, ...]


@dataclass(frozen=True)
class RotorArrays:
    """The rotor layout as arrays (one row per rotor), for the effectiveness matrix's inner loop.

    Attributes
    ----------
    tilt_axis, thrust_axis : ndarray, shape (n, 3)
        Unit vectors, body axes: the tilt axis ``k`` and the untilted thrust direction ``v``.
    tilt_cross_thrust : ndarray, shape (n, 3)
        ``k × v`` (the Rodrigues rotation's sine term).
    tilt_along_thrust : ndarray, shape (n, 3)
        ``k (k · v)`` (the part of ``v`` the rotation keeps).
    positions_m : ndarray, shape (n, 3)
        Rotor hubs relative to the CG, body axes [m].
    spins : ndarray, shape (n,)
        +1 or -1: the sense of the rotor's reaction torque.
    """

    tilt_axis: np.ndarray
    thrust_axis: np.ndarray
    tilt_cross_thrust: np.ndarray
    tilt_along_thrust: np.ndarray
    positions_m: np.ndarray
    spins: np.ndarray

    @classmethod
    def of(cls, rotors: tuple[Rotor, ...]) -> RotorArrays:
        """Stack the rotors' vectors (``k × v`` and ``k (k · v)`` computed as the rotation uses them)."""
        k = np.array([r.tilt_axis for r in rotors], dtype=float).reshape(-1, 3)
        v = np.array([r.thrust_axis for r in rotors], dtype=float).reshape(-1, 3)
        arrays = cls(
            tilt_axis=k,
            thrust_axis=v,
            tilt_cross_thrust=cross_rows(k, v),
            tilt_along_thrust=k * np.sum(k * v, axis=1, keepdims=True),
            positions_m=np.array([r.position_m for r in rotors], dtype=float).reshape(-1, 3),
            spins=np.array([r.spin for r in rotors], dtype=float),
        )
        for value in vars(arrays).values():
            value.setflags(write=False)
        return arrays


@dataclass(frozen=True)
class Plant:
    """An aircraft: mass properties, rotors and (optionally) its aerodynamic build-up.

    Attributes
    ----------
    name : str
    mass_kg, g_m_s2, rho_kg_m3 : float
    inertia_kg_m2 : ndarray, shape (3, 3)
        Inertia tensor about the CG, body axes, positive definite.
    diameter_m, thrust_coefficient, torque_coefficient : float
        Rotor type: ``T = C_T ρ D^4 ω^2/(4π^2)``, ``N = C_N ρ D^5 ω^2/(4π^2)``.
    omega_min_rad_s, omega_max_rad_s : float
    rotors : tuple of Rotor
    aero : Aero or None
    source : str
        The file it was read from.
    uncertainty : dict
        Uncertain parameters (``[uncertainty]`` of the file): name to
        ``{"distribution": "uniform", "low", "high"}`` or ``{"distribution":
        "normal", "mean", "std"}`` (arrays); empty for a sample-free plant.
    source_sha256 : str
        SHA-256 (hex) of the bytes of the file it was read from ("" for a
        plant made in code).
    """

    name: str
    mass_kg: float
    g_m_s2: float
    rho_kg_m3: float
    inertia_kg_m2: np.ndarray
    diameter_m: float
    thrust_coefficient: float
    torque_coefficient: float
    omega_min_rad_s: float
    omega_max_rad_s: float
    rotors: tuple[Rotor, ...]
    aero: Aero | None
    source: str = ""
    uncertainty: dict = field(default_factory=dict)
    source_sha256: str = ""

    @property
    def n_rotors(self) -> int:
        return len(self.rotors)

    @property
    def weight_n(self) -> float:
        """m g [N]."""
        return self.mass_kg * self.g_m_s2

    @property
    def tilts_rad(self) -> np.ndarray:
        """The file's preliminary tilt of each rotor [rad], shape (n_rotors,)."""
        return np.array([r.tilt_rad for r in self.rotors])

    @property
    def tilt_signs(self) -> np.ndarray:
        """The sign pattern of the tilts: ``sign(tilt)`` per rotor, a zero tilt counting as +1, shape (n_rotors,).

        The one rule of alloc for a single tilt angle φ: rotor i gets ``tilt_signs[i] * φ`` (``--tilt-deg PHI``, the
        single-variable design).
        """
        signs = np.sign(self.tilts_rad)
        signs[signs == 0] = 1.0
        return signs

    def tilts_from_deg(self, values: object) -> np.ndarray:
        """Rotor tilts [rad] from one angle or one per rotor [deg].

        Parameters
        ----------
        values : float or sequence of float
            One angle φ: rotor i gets ``tilt_signs[i] * φ`` (the file's sign
            pattern, zero tilts counting as +1).  ``n_rotors`` angles: the
            signed tilt of each rotor, in rotor order, as a design reports them.

        Returns
        -------
        ndarray, shape (n_rotors,)

        Raises
        ------
        InputError
            Another number of angles, or a non-finite one.
        """
        arr = np.atleast_1d(np.asarray(values, dtype=float))
        if arr.ndim != 1 or arr.size not in (1, self.n_rotors):
            raise InputError(f"tilts: expected one angle or {self.n_rotors} (one per rotor of {self.name}); got {arr.size}")
        if not np.all(np.isfinite(arr)):
            raise InputError(f"tilts: every angle must be finite; got {arr.tolist()}")
        return np.radians(arr[0]) * self.tilt_signs if arr.size == 1 else np.radians(arr)

    def with_tilts(self, tilts_rad: object) -> Plant:
        """This plant with other rotor tilts ``tilts_rad`` [rad] (shape (n_rotors,)); everything else, source and hash
        included, kept."""
        import dataclasses

        t = np.asarray(tilts_rad, dtype=float)
        if t.shape != (self.n_rotors,) or not np.all(np.isfinite(t)):
            raise InputError(f"tilts_rad must be {self.n_rotors} finite angles; got shape {t.shape}")
        rotors = tuple(dataclasses.replace(r, tilt_rad=float(a)) for r, a in zip(self.rotors, t))
        return dataclasses.replace(self, rotors=rotors)

    @property
    def thrust_per_u(self) -> float:
        """Thrust per unit ``u = ω^2``: ``C_T ρ D^4 / (4π^2)`` [N s^2]."""
        return self.thrust_coefficient * self.rho_kg_m3 * self.diameter_m**4 / (4 * math.pi**2)

    @property
    def torque_per_u(self) -> float:
        """Reaction torque per unit ``u = ω^2``: ``C_N ρ D^5 / (4π^2)`` [N m s^2]."""
        return self.torque_coefficient * self.rho_kg_m3 * self.diameter_m**5 / (4 * math.pi**2)

    @cached_property
    def rotor_arrays(self) -> RotorArrays:
        """The rotors' geometry as arrays, built once per plant (read-only; see :class:`RotorArrays`)."""
        return RotorArrays.of(self.rotors)

    @property
    def u_min(self) -> np.ndarray:
        """Lower input limits ``ω_min^2`` [rad^2/s^2], shape (n_rotors,)."""
        return np.full(self.n_rotors, self.omega_min_rad_s**2)

    @property
    def u_max(self) -> np.ndarray:
        """Upper input limits ``ω_max^2`` [rad^2/s^2], shape (n_rotors,)."""
        return np.full(self.n_rotors, self.omega_max_rad_s**2)


def inertia_tensor(xx: float, yy: float, zz: float, xy: float = 0.0, xz: float = 0.0, yz: float = 0.0) -> np.ndarray:
    """Inertia tensor from moments and products of inertia (``Ixz = ∫ x z dm``).

    Parameters
    ----------
    xx, yy, zz : float
        Moments of inertia ``Ixx``, ``Iyy``, ``Izz`` about the CG, body axes [kg m²].
    xy, xz, yz : float
        Products of inertia ``Ixy = ∫ x y dm``, ``Ixz = ∫ x z dm``,
        ``Iyz = ∫ y z dm`` [kg m²]; 0 by default.

    Returns
    -------
    ndarray, shape (3, 3)
        ``[[Ixx, -Ixy, -Ixz], [-Ixy, Iyy, -Iyz], [-Ixz, -Iyz, Izz]]`` [kg m²]
        (not checked for positive definiteness here).
    """
    return np.array([[xx, -xy, -xz], [-xy, yy, -yz], [-xz, -yz, zz]], dtype=float)


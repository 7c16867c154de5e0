"""Rotor forces and moments, the effectiveness matrix B(p) and the hover attainable moment set.

Each rotor i with input ``u_i = ω_i^2`` [rad^2/s^2] produces the thrust
``T_i = k_T u_i`` along its tilted thrust direction ``a_i`` and the reaction
torque ``-spin_i k_N u_i a_i``, with ``k_T = C_T ρ D^4/(4π^2)`` and
``k_N = C_N ρ D^5/(4π^2)``.  Its moment about the CG is
``r_i × (T_i a_i) - spin_i k_N u_i a_i``.  Generalized forces (the channels):
``n_z = -F_z/(m g)`` (load factor, positive up) and ``(p_dot, q_dot, r_dot) =
I^-1 M`` [rad/s^2].
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._validate import as_vector
from ..errors import ShapeError
from ..geometry.ams import AttainableMomentSet
from .channels import CHANNEL_UNITS, CHANNELS, ROTOR_INPUT_UNIT, check_channels, hover_point, to_channels
from .frames import cross_rows
from .plant_model import Plant

__all__ = [
    "FORCE_MOMENT_ROWS",
    "TiltEffectiveness",
    "effectiveness_matrix",
    "force_moment_matrix",
    "hover_ams",
    "rotor_forces_moments",
    "thrust_directions",
    "tilt_effectiveness",
]


def _tilts(plant: Plant, tilts: object) -> np.ndarray:
    if tilts is None:
        return plant.tilts_rad
    return as_vector(tilts, "tilts", plant.n_rotors)


def thrust_directions(plant: Plant, tilts: object = None) -> np.ndarray:
    """Unit thrust direction of each rotor after its tilt (Rodrigues rotation about its tilt axis).

    Parameters
    ----------
    plant : Plant
    tilts : array_like, shape (n_rotors,), optional
        Tilt angles [rad] (default: the plant file's preliminary design).

    Returns
    -------
    ndarray, shape (n_rotors, 3)
    """
    t = _tilts(plant, tilts)
    rotors = plant.rotor_arrays
    c, s = np.cos(t)[:, None], np.sin(t)[:, None]
    # v cos t + (k × v) sin t + k (k · v)(1 - cos t)
    return rotors.thrust_axis * c + rotors.tilt_cross_thrust * s + rotors.tilt_along_thrust * (1 - c)


def rotor_forces_moments(plant: Plant, u: object, tilts: object = None) -> tuple[np.ndarray, np.ndarray]:
    """Total propulsive force and moment about the CG for inputs ``u = ω^2``.

    Parameters
    ----------
    plant : Plant
    u : array_like, shape (n_rotors,)
        ``ω_i^2`` [rad^2/s^2].
    tilts : array_like, shape (n_rotors,), optional
        Tilt angles [rad].

    Returns
    -------
    force : ndarray, shape (3,)
        Body axes [N].
    moment : ndarray, shape (3,)
        Body axes, about the CG [N m].
    """
    u = as_vector(u, "u", plant.n_rotors)
    a = thrust_directions(plant, tilts)
    thrust = plant.thrust_per_u * u[:, None] * a  # (n, 3)
    rotors = plant.rotor_arrays
    moment = np.cross(rotors.positions_m, thrust) - (rotors.spins * plant.torque_per_u * u)[:, None] * a
    return thrust.sum(axis=0), moment.sum(axis=0)


def effectiveness_matrix(plant: Plant, tilts: object = None, channels: Sequence[str] = CHANNELS) -> np.ndarray:
    """The effectiveness matrix B: generalized forces per unit ``u_i = ω_i^2``.

    Parameters
    ----------
    plant : Plant
    tilts : array_like, shape (n_rotors,), optional
        Tilt angles [rad] (default: the plant file's preliminary design).
    channels : sequence of str
        Rows, any subset of ``("n_z", "p_dot", "q_dot", "r_dot")`` in any order.

    Returns
    -------
    ndarray, shape (len(channels), n_rotors)
        ``n_z`` per rad^2/s^2 and rad/s^2 per rad^2/s^2.
    """
    chosen = check_channels(channels)
    return np.array(tilt_effectiveness(plant, chosen)(_tilts(plant, tilts)))  # the one B(tilts) of the package


def _per_unit_of_directions(plant: Plant, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Thrust along -z [N] (shape (n,)) and body moment [N m] (shape (n, 3)) per unit ``u_i`` for thrust directions ``a`` (n, 3): linear in ``a``."""
    rotors = plant.rotor_arrays
    force = plant.thrust_per_u * a  # per unit u, (n, 3)
    moment = cross_rows(rotors.positions_m, force) - (rotors.spins * plant.torque_per_u)[:, None] * a
    return -force[:, 2], moment


@dataclass(frozen=True)
class TiltEffectiveness:
    """The effectiveness as a function of the tilts alone: ``B(t) = constant + cos_part cos t + sin_part sin t``.

    Rodrigues' rotation makes each thrust direction ``a_i(t_i) = k (k . v) +
    (v - k (k . v)) cos t_i + (k × v) sin t_i``, and every column of B is a
    linear map of its rotor's thrust direction (thrust, moment arm, reaction
    torque, then the mass and inertia), so B(t) is exactly this sum, column by
    column.  Built once per plant and channel selection, one B costs three
    products and two sums: what the design optimizer evaluates thousands of
    times.  It is the package's one B(tilts): :func:`effectiveness_matrix`
    and :func:`force_moment_matrix` evaluate it (tested against the rotor
    model applied to each rotated thrust direction, to a few ulp).

    Attributes
    ----------
    constant, cos_part, sin_part : ndarray, shape (k, n_rotors)
        Read-only; in the units of :func:`effectiveness_matrix` (or of
        :func:`force_moment_matrix`).
    """

    constant: np.ndarray
    cos_part: np.ndarray
    sin_part: np.ndarray

    def __call__(self, tilts: np.ndarray) -> np.ndarray:
        """B at ``tilts`` [rad], shape (n_rotors,) (finite; validated by shape only): shape (k, n_rotors)."""
        t = np.asarray(tilts, dtype=float)
        if t.shape != (self.constant.shape[1],):
            raise ShapeError(f"tilts must have shape ({self.constant.shape[1]},); got shape {t.shape}")
        return self.constant + self.cos_part * np.cos(t) + self.sin_part * np.sin(t)


def tilt_effectiveness(plant: Plant, channels: Sequence[str] = CHANNELS, *, unscaled: bool = False) -> TiltEffectiveness:
    """The effectiveness of ``plant`` as a function of its tilts (see :class:`TiltEffectiveness`).

    Parameters
    ----------
    plant : Plant
    channels : sequence of str
        Rows, any subset of ``("n_z", "p_dot", "q_dot", "r_dot")`` in any order.
    unscaled : bool
        False: channel units (:func:`effectiveness_matrix`); True: thrust [N]
        and moments [N m] (:func:`force_moment_matrix`).

    Returns
    -------
    TiltEffectiveness
    """
    chosen = check_channels(channels)
    rotors = plant.rotor_arrays

    def matrix(a: np.ndarray) -> np.ndarray:
        thrust, moment = _per_unit_of_directions(plant, a)
        out = _force_moment_rows(thrust, moment, chosen) if unscaled else to_channels(plant, thrust, moment, chosen).T
        out = np.ascontiguousarray(out)
        out.flags.writeable = False
        return out

    return TiltEffectiveness(
        constant=matrix(rotors.tilt_along_thrust),
        cos_part=matrix(rotors.thrust_axis - rotors.tilt_along_thrust),
        sin_part=matrix(rotors.tilt_cross_thrust),
    )


#: The physical generalized force behind each channel: thrust T [N] for ``n_z``, body moments L, M, N [N m] for the rates.
FORCE_MOMENT_ROWS: dict[str, str] = {"n_z": "T", "p_dot": "L", "q_dot": "M", "r_dot": "N"}


def force_moment_matrix(plant: Plant, tilts: object = None, channels: Sequence[str] = CHANNELS) -> np.ndarray:
    """The unscaled effectiveness: thrust [N] and body moments [N m] per unit ``u_i = ω_i^2``.

    Row ``n_z`` is the thrust T along -z (``n_z`` times the weight), rows
    ``p_dot``, ``q_dot``, ``r_dot`` are the moments L, M, N about the CG (what
    the inertia turns into those accelerations): the effectiveness before the
    mass and inertia make it channel units (:data:`FORCE_MOMENT_ROWS`).

    Parameters
    ----------
    plant : Plant
    tilts : array_like, shape (n_rotors,), optional
        Tilt angles [rad] (default: the plant file's preliminary design).
    channels : sequence of str
        Rows, any subset of ``("n_z", "p_dot", "q_dot", "r_dot")`` in any order.

    Returns
    -------
    ndarray, shape (len(channels), n_rotors)
        N per rad^2/s^2 (``n_z`` row) and N m per rad^2/s^2 (rate rows).
    """
    chosen = check_channels(channels)
    return np.array(tilt_effectiveness(plant, chosen, unscaled=True)(_tilts(plant, tilts)))


def _force_moment_rows(thrust: np.ndarray, moment: np.ndarray, chosen: tuple[str, ...]) -> np.ndarray:
    """Rows T [N] and L, M, N [N m] of the chosen channels from per-rotor thrust (n,) and moment (n, 3)."""
    rows = {"n_z": thrust, "p_dot": moment[:, 0], "q_dot": moment[:, 1], "r_dot": moment[:, 2]}
    return np.vstack([rows[c] for c in chosen])


def hover_ams(plant: Plant, tilts: object = None, channels: Sequence[str] = CHANNELS) -> AttainableMomentSet:
    """The attainable moment set of the rotors with its origin at hover.

    Inputs are ``u_i = ω_i^2`` in ``[ω_min^2, ω_max^2]``; the origin is the
    hover point (n_z = 1, zero angular acceleration), so rays and margins are
    measured from hover.

    Parameters
    ----------
    plant : Plant
        Mass, inertia, rotor type and rotor layout.
    tilts : array_like, shape (n_rotors,), optional
        Tilt angles [rad] (default: the plant file's preliminary design).
    channels : sequence of str
        Coordinates of the set, any subset of ``("n_z", "p_dot", "q_dot",
        "r_dot")`` in any order.

    Returns
    -------
    AttainableMomentSet
        Of ``B u`` with ``B`` from :func:`effectiveness_matrix`, in ``n_z`` [1]
        and rad/s², origin at the hover point in these channels; it carries
        the channel names and their units (and ``"u"``'s, rad²/s²).

    Raises
    ------
    OriginOutsideError
        If the rotors cannot hold hover (e.g. too little thrust).
    """
    chosen = check_channels(channels)
    B = effectiveness_matrix(plant, tilts, chosen)
    units = {c: CHANNEL_UNITS[c] for c in chosen} | {"u": ROTOR_INPUT_UNIT}
    return AttainableMomentSet(B, plant.u_min, plant.u_max, origin=hover_point(chosen), channels=chosen, units=units)

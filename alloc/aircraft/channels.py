"""The generalized-force channels: names, selection, the hover point and the one mapping from forces and moments.

Channels (the "moment space" of the papers): ``n_z`` (load factor,
thrust/(m g), positive up), ``p_dot``, ``q_dot``, ``r_dot`` (angular
accelerations I⁻¹ M, rad/s²).  Any non-empty subset, in any order.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..errors import InputError
from .plant_model import Plant

__all__ = ["CHANNELS", "CHANNEL_UNITS", "ROTOR_INPUT_UNIT", "check_channels", "hover_point", "to_channels"]

#: Every channel, in the papers' order.
CHANNELS: tuple[str, ...] = ("n_z", "p_dot", "q_dot", "r_dot")

#: The SI unit of each channel (``n_z`` is a load factor, thrust / (m g)); a plant's hover AMS carries them.
CHANNEL_UNITS: dict[str, str] = {"n_z": "1", "p_dot": "rad/s^2", "q_dot": "rad/s^2", "r_dot": "rad/s^2"}

#: The unit of a rotor input u = omega^2 of a plant's AMS.
ROTOR_INPUT_UNIT = "rad^2/s^2 (u = omega^2)"


def check_channels(channels: Sequence[str]) -> tuple[str, ...]:
    """Validate a channel selection (a non-empty subset of :data:`CHANNELS`, no repeats).

    Parameters
    ----------
    channels : sequence of str or str
        Channel names from ``("n_z", "p_dot", "q_dot", "r_dot")`` in any
        order; a single string is taken as a one-channel selection.

    Returns
    -------
    tuple of str
        The selection in the order given.

    Raises
    ------
    InputError
        An unknown name, an empty selection or a repeated name.
    """
    if isinstance(channels, str):
        channels = (channels,)
    chosen = tuple(channels)
    unknown = [c for c in chosen if c not in CHANNELS]
    if unknown or not chosen or len(set(chosen)) != len(chosen):
        raise InputError(
            f"channels must be distinct names from {', '.join(CHANNELS)}; got {', '.join(map(str, chosen)) or '(none)'}"
        )
    return chosen


def hover_point(channels: Sequence[str] = CHANNELS) -> np.ndarray:
    """The hover equilibrium in the chosen channels: n_z = 1, zero angular acceleration."""
    return np.array([1.0 if c == "n_z" else 0.0 for c in check_channels(channels)])


def to_channels(plant: Plant, thrust_n: np.ndarray, moment_nm: np.ndarray, channels: Sequence[str] = CHANNELS) -> np.ndarray:
    """The channel values of a thrust and a body moment: ``n_z = T/(m g)``, ``(ṗ, q̇, ṙ) = I⁻¹ M``.

    Parameters
    ----------
    plant : Plant
        Mass and inertia.
    thrust_n : ndarray, shape (n,)
        Thrust along the body's -z axis (up in hover) [N].
    moment_nm : ndarray, shape (n, 3)
        Body moment about the CG [N m].
    channels : sequence of str
        Columns of the result (validated).

    Returns
    -------
    ndarray, shape (n, len(channels))
        ``n_z`` in 1 (absolute, not a deviation), rates in rad/s².
    """
    chosen = check_channels(channels)
    ang = np.linalg.solve(plant.inertia_kg_m2, np.asarray(moment_nm, float).T)  # (3, n)
    values = {"n_z": np.asarray(thrust_n, float) / plant.weight_n, "p_dot": ang[0], "q_dot": ang[1], "r_dot": ang[2]}
    return np.column_stack([values[c] for c in chosen])

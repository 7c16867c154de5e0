"""The ``units`` field of every file the commands write: each channel's SI unit and what the units cover."""

from __future__ import annotations

from collections.abc import Iterable

from ..aircraft.channels import CHANNEL_UNITS, ROTOR_INPUT_UNIT

__all__ = ["CHANNEL_UNITS", "REPORT_UNITS_NOTE", "ROTOR_INPUT_UNIT", "units_field"]

#: What the units of an analysis report (rms, failures, uncertainty, optimize) cover.
REPORT_UNITS_NOTE = ("the requirements' scales and maneuver, points, directions and accelerations relative to hover (n_z as a "
                     "deviation from 1); margins and scales are dimensionless; keys ending in _deg are degrees, _m_s m/s, _s seconds")


def units_field(channels: Iterable[str], *, note: str = "", **more: str) -> dict[str, str]:
    """The ``units`` field of a written file: each channel's unit, any further quantity's, and what they apply to.

    Parameters
    ----------
    channels : sequence of str
        The file's channels.
    note : str
        What the units cover in this file, appended to the SI statement.
    **more : str
        Further quantities and their units (``u="rad^2/s^2 (u = omega^2)"``).

    Returns
    -------
    dict of str to str
    """
    out = {c: CHANNEL_UNITS[c] for c in channels} | dict(more)
    out["convention"] = "SI: every value of a channel is in the unit above" + (f"; {note}" if note else "")
    return out

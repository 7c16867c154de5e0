"""A plant's hover AMS carries its channels and their units, in the order asked, and writes them with the set."""

from __future__ import annotations

import pytest
from numpy.testing import assert_array_equal

from alloc.aircraft import hover_ams, load_plant
from alloc.aircraft.channels import CHANNEL_UNITS, ROTOR_INPUT_UNIT
from alloc.geometry import AttainableMomentSet


@pytest.mark.parametrize("channels", [("n_z", "p_dot", "q_dot", "r_dot"), ("r_dot", "n_z", "p_dot")])
def test_hover_ams_names_its_rows_and_their_units(channels):
    ams = hover_ams(load_plant("quad4"), None, channels)
    assert ams.channels == channels
    assert ams.units == {c: CHANNEL_UNITS[c] for c in channels} | {"u": ROTOR_INPUT_UNIT}
    assert CHANNEL_UNITS == {"n_z": "1", "p_dot": "rad/s^2", "q_dot": "rad/s^2", "r_dot": "rad/s^2"}  # SI, as the papers
    data = ams.to_dict()
    assert data["channels"] == list(channels) and data["units"] == ams.units
    again = AttainableMomentSet(data["B"], data["u_min"], data["u_max"], origin=data["origin"], channels=data["channels"],
                                units=data["units"])
    assert_array_equal(again.B, ams.B) and again.channels == ams.channels

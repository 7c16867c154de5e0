"""Regenerate rotor8.json: the 3-channel hover AMS of the reference vehicle evtol8, in normalised inputs.

The effectiveness matrix of data/plants/evtol8.toml at its preliminary tilt
(phi = 5 deg), channels (n_z, p_dot, r_dot), scaled to u_i = omega_i^2 /
omega_max^2 in [0, 1]; origin at hover (n_z = 1, no angular acceleration).
The same set as `alloc verify --plant evtol8` up to the scaling of u.
Run from the repository root: python data/sets/make_rotor8.py
"""

import json
from pathlib import Path

from alloc.aircraft import effectiveness_matrix, hover_point, load_plant

CHANNELS = ("n_z", "p_dot", "r_dot")
plant = load_plant(Path(__file__).resolve().parents[1] / "plants" / "evtol8.toml")
B = effectiveness_matrix(plant, None, CHANNELS) * plant.omega_max_rad_s**2
out = {
    "description": (
        "evtol8 at phi = 5 deg: channels (n_z, p_dot, r_dot) per u = omega^2/omega_max^2 in [0, 1], "
        "origin at hover; made by data/sets/make_rotor8.py"
    ),
    "channels": list(CHANNELS),
    "units": {"n_z": "1", "p_dot": "rad/s^2", "r_dot": "rad/s^2", "u": "omega^2/omega_max^2"},
    "B": B.round(12).tolist(),
    "u_min": [0.0] * plant.n_rotors,
    "u_max": [1.0] * plant.n_rotors,
    "origin": hover_point(CHANNELS).tolist(),
}
Path(__file__).with_name("rotor8.json").write_text(json.dumps(out, indent=2) + "\n")

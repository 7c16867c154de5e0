"""Regenerate rotor8.json, the built-in default set of `alloc verify`.

A fixed 3 x 8 rotor-like set: eight tilted hover rotors of a lift-and-cruise
eVTOL (25 kg; Ixx 4.5, Iyy 3.5, Izz 7.5, Ixz -0.2 kg m^2; rotors of 0.5 m
diameter, C_T 0.09, C_N 0.0045, omega <= 650 rad/s, at x = +1.05, +0.45,
-0.45, -1.05 m, y = -0.7 m (P1-P4) and +0.7 m (P5-P8), z = -0.15 m, tilted
about body x by p = [5, -5, 5, -5, -5, 5, -5, 5] deg).  Channels (n_z, p_dot,
r_dot) per unit u_i = omega_i^2 / omega_max^2, u in [0, 1]; origin at hover
(n_z = 1, no angular acceleration).  Run: python data/sets/make_rotor8.py
"""

import json
import math
from pathlib import Path

import numpy as np

mass, g, rho = 25.0, 9.81, 1.225
inertia = np.array([[4.5, 0.0, -0.2], [0.0, 3.5, 0.0], [-0.2, 0.0, 7.5]])
diameter, c_t, c_n, omega_max = 0.5, 0.09, 0.0045, 650.0
x = [1.05, 0.45, -0.45, -1.05] * 2
y = [-0.7] * 4 + [0.7] * 4
z = -0.15
tilt = np.radians([5, -5, 5, -5, -5, 5, -5, 5])

thrust = c_t * rho * diameter**4 * omega_max**2 / (4 * math.pi**2)
torque = c_n * rho * diameter**5 * omega_max**2 / (4 * math.pi**2)
columns = []
for xi, yi, phi in zip(x, y, tilt):
    axis = np.array([0.0, math.sin(phi), -math.cos(phi)])  # thrust direction after tilt about body x
    spin = -math.copysign(1.0, xi * phi)  # reaction yaw adds to the tilt-induced yaw
    moment = np.cross([xi, yi, z], thrust * axis) + spin * torque * axis
    ang_acc = np.linalg.solve(inertia, moment)
    columns.append([-thrust * axis[2] / (mass * g), ang_acc[0], ang_acc[2]])
B = np.array(columns).T
out = {
    "description": (
        "Eight tilted hover rotors of a lift-and-cruise eVTOL at phi = 5 deg: channels (n_z, p_dot, r_dot) "
        "per u = omega^2/omega_max^2 in [0, 1], origin at hover; made by data/sets/make_rotor8.py"
    ),
    "channels": ["n_z", "p_dot", "r_dot"],
    "units": {"n_z": "1", "p_dot": "rad/s^2", "r_dot": "rad/s^2", "u": "omega^2/omega_max^2"},
    "B": B.round(12).tolist(),
    "u_min": [0.0] * 8,
    "u_max": [1.0] * 8,
    "origin": [1.0, 0.0, 0.0],
}
Path(__file__).with_name("rotor8.json").write_text(json.dumps(out, indent=2) + "\n")

"""Your own effectiveness matrix, end to end: the attainable moment set, ray scales, direct allocation.

A small aircraft with six control surfaces; B maps deflections [rad] to the
moment coefficients (C_l, C_m, C_n).  The script

1. builds the AMS of ``m = B u`` with box limits and writes it as a set file
   (``own_set.json``, usable as ``alloc scale --set own_set.json ...``);
2. computes the boundary scale λ(d) of a few directions with the closed-form
   facets (``hrep``) and with the HiGHS linear program (``lp:highs``);
3. allocates one demand inside the set and one outside it.

Run:  python examples/own_matrix.py [OUT_DIR]   (default: a new temporary folder)
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

import numpy as np

import alloc

# Columns: left and right elevon, left and right flap, canard, rudder.  Rows: C_l, C_m, C_n per rad.
B = np.array(
    [
        [-0.60, 0.60, -0.30, 0.30, 0.00, 0.05],
        [0.80, 0.80, 0.50, 0.50, -0.40, 0.00],
        [0.05, -0.05, 0.02, -0.02, 0.00, -0.30],
    ]
)
u_min = np.radians([-30.0, -30.0, -20.0, -20.0, -55.0, -30.0])  # rad
u_max = np.radians([30.0, 30.0, 20.0, 20.0, 25.0, 30.0])  # rad


def main(out: Path) -> None:
    # The set, seen from the origin 0 (zero moment; inside because 0 lies in every [u_min, u_max]).
    ams = alloc.AttainableMomentSet(B, u_min, u_max)
    print(f"AMS: k = {ams.k} moments, m = {ams.m} effectors, {ams.n_facets} facets")
    print(f"volume = {ams.volume:.12g}")
    # H-representation: normals @ (x - origin) <= offsets, unit normals, offsets >= 0.
    assert np.allclose(np.linalg.norm(ams.normals, axis=1), 1.0) and np.all(ams.offsets >= 0)

    # The set file every command reads (B, u_min, u_max, origin), with labels the loader ignores.
    set_file = out / "own_set.json"
    set_file.write_text(json.dumps(ams.to_dict() | {"channels": ["C_l", "C_m", "C_n"], "units": {"u": "rad"}}, indent=2))
    print(f"wrote {set_file}")

    # A batch of directions is (n, k), one per row; λ is in units of each row's length.
    directions = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 1.0, 1.0]])
    lam_hrep = alloc.boundary_scale(ams, directions)  # method="hrep" (default)
    lam_lp = alloc.boundary_scale(ams, directions, method="lp:highs")
    print("direction          lambda hrep        lambda lp:highs")
    for d, a, b in zip(directions, lam_hrep, lam_lp):
        print(f"{np.array2string(d, precision=1):16s} {a:.12g}  {b:.12g}")
    for i, a in enumerate(lam_hrep):
        print(f"lambda[{i}] = {a:.15g}")
    print(f"max relative difference hrep vs lp:highs = {np.max(np.abs(lam_hrep - lam_lp) / lam_lp):.2e}")

    # Direct allocation: demands are relative to the origin.  Half-way to the boundary is attainable
    # (λ = 2 for that demand); twice the boundary is not and is scaled back onto it (λ = 0.5).
    d = directions[3]
    demands = np.array([0.5 * lam_hrep[3] * d, 2.0 * lam_hrep[3] * d])
    res = alloc.direct_allocation(ams, demands)
    for i in range(2):
        print(f"demand {i}: scale {res.scale[i]:.6g}, attainable {bool(res.attainable[i])}, "
              f"u [deg] {np.array2string(np.degrees(res.u[i]), precision=2)}")
        print(f"achieved[{i}] = {np.array2string(res.achieved[i], precision=15, separator=', ')}")
    # The commands stay within their limits and produce the achieved moment.
    assert np.all((res.u >= u_min) & (res.u <= u_max))
    print(f"max |B u - achieved| = {np.max(res.residual):.1e}")


if __name__ == "__main__":
    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="alloc-own-matrix-"))
    folder.mkdir(parents=True, exist_ok=True)
    main(folder)

"""Shared fixtures: random sets with asymmetric limits and the named degenerate cases."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from alloc import AttainableMomentSet


@pytest.fixture(scope="session", autouse=True)
def _private_aero_cache(tmp_path_factory):
    """Tables built for test plants go to a folder of this test run, never to the user's cache (ALLOC_CACHE_DIR)."""
    import os

    previous = os.environ.get("ALLOC_CACHE_DIR")
    os.environ["ALLOC_CACHE_DIR"] = str(tmp_path_factory.mktemp("alloc-cache"))
    yield
    if previous is None:
        os.environ.pop("ALLOC_CACHE_DIR", None)
    else:
        os.environ["ALLOC_CACHE_DIR"] = previous


def assert_message(info: pytest.ExceptionInfo, *parts: str) -> None:
    """The raised error's message holds each of ``parts`` as whole words: what a user reads in it (the argument's
    name, what was found, what was expected), in any order and whatever the wording around them."""
    text = str(info.value)
    missing = [part for part in parts if not re.search(rf"(?<!\w){re.escape(part)}(?!\w)", text)]
    assert not missing, f"{missing} not in the message {text!r}"


def random_set(k: int, m: int, seed: int, *, inside: bool = True) -> AttainableMomentSet:
    """A random set with asymmetric limits and an origin at a random interior point."""
    rng = np.random.default_rng(seed)
    B = rng.standard_normal((k, m))
    u_min = -rng.random(m) - 0.05
    u_max = rng.random(m) + 0.1
    origin = B @ (u_min + (u_max - u_min) * rng.uniform(0.2, 0.8, m)) if inside else None
    return AttainableMomentSet(B, u_min, u_max, origin=origin)


def identity_set(lo, hi, origin=None) -> AttainableMomentSet:
    """B = I with the limits ``lo``, ``hi`` (length k each): effector j makes channel j alone."""
    lo = np.asarray(lo, float)
    return AttainableMomentSet(np.eye(lo.size), lo, np.asarray(hi, float), origin=origin)


def _degenerate_matrices() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(42)
    out = {}
    B = rng.standard_normal((3, 7))
    B[:, 3] = 2.5 * B[:, 0]
    out["parallel-columns"] = B
    B = rng.standard_normal((3, 7))
    B[:, 5] = -0.7 * B[:, 2]
    out["antiparallel-columns"] = B
    B = rng.standard_normal((3, 7))
    B[:, 2] = 0.3 * B[:, 0] - 1.7 * B[:, 1]
    B[:, 4] = B[:, 0] + B[:, 1]
    out["three-coplanar-columns"] = B
    B = rng.standard_normal((3, 7))
    B[:, 2] = 0.0
    out["zero-column"] = B
    out["small-integer"] = np.array(
        [[1, 1, 1, 1, 0, 0, 1], [1, -1, 0, 0, 1, 1, 0], [0, 0, 1, -1, 1, -1, 2]], dtype=float
    )
    out["octocopter-integer"] = np.array(
        [[1] * 8, [1, 1, 1, 1, -1, -1, -1, -1], [1, -1, 1, -1, 1, -1, 1, -1]], dtype=float
    )
    B = rng.standard_normal((3, 7))
    B[:, 1] = B[:, 0] + 1e-9 * rng.standard_normal(3)
    out["near-parallel-1e-9"] = B
    B = rng.standard_normal((4, 9))
    B[:, 4] = B[:, 0] - B[:, 1] + 0.5 * B[:, 2]
    B[:, 7] = -B[:, 3]
    out["4d-dependent-columns"] = B
    return out


DEGENERATE = _degenerate_matrices()


@pytest.fixture(params=sorted(DEGENERATE))
def degenerate_set(request) -> tuple[str, AttainableMomentSet]:
    B = DEGENERATE[request.param]
    rng = np.random.default_rng(7)
    m = B.shape[1]
    u_min = -rng.random(m) - 0.1
    u_max = rng.random(m) + 0.1
    origin = B @ (u_min + (u_max - u_min) * rng.uniform(0.3, 0.7, m))
    return request.param, AttainableMomentSet(B, u_min, u_max, origin=origin)


#: Bound on the platform dependence of a regenerated aerodynamic table, in units in the last place of each
#: column's largest magnitude: every entry is a sum over at most 7 components of products of a few libm
#: results (sin, cos, atan2: within 1 ulp each, but not the same bits on every libm) and q-normalised areas,
#: so its rounding stays within a few tens of ulp of the column's largest value.
TABLE_ULPS = 32


def assert_tables_close(new_csv, committed_csv, *, ulps: int = TABLE_ULPS, show: int = 5) -> None:
    """A regenerated coefficient table is the committed one: same header and grid exactly, values to ``ulps``.

    Fails fast with a count and the first ``show`` differing rows, never a whole-file diff (pytest's
    difflib diff of two 10,000-line texts runs for tens of minutes).
    """
    new_lines = Path(new_csv).read_text().splitlines()
    old_lines = Path(committed_csv).read_text().splitlines()
    assert new_lines[:1] == old_lines[:1], f"header {new_lines[:1]} differs from the committed {old_lines[:1]}"
    assert len(new_lines) == len(old_lines), f"{len(new_lines)} lines against the committed {len(old_lines)}"
    new = np.array([[float(v) for v in ln.split(",")] for ln in new_lines[1:]])
    old = np.array([[float(v) for v in ln.split(",")] for ln in old_lines[1:]])
    grid_diff = np.flatnonzero(np.any(new[:, :2] != old[:, :2], axis=1))
    assert grid_diff.size == 0, f"{grid_diff.size} rows have other grid nodes; first: line {grid_diff[0] + 2}"
    tol = ulps * np.finfo(float).eps * np.max(np.abs(old[:, 2:]), axis=0)
    bad = np.flatnonzero(np.any(np.abs(new[:, 2:] - old[:, 2:]) > tol, axis=1))
    if bad.size:
        rows = "\n".join(f"  line {i + 2}: new {new_lines[i + 1]}\n  {'':{len(str(i + 2)) + 5}} was {old_lines[i + 1]}"
                         for i in bad[:show])
        raise AssertionError(f"{bad.size} of {old.shape[0]} rows differ by more than {ulps} ulp of their column's "
                             f"largest value (tolerances {tol}); the first {min(show, bad.size)}:\n{rows}")


def assert_table_metadata_matches(new_json, committed_json) -> None:
    """The regenerated table's JSON is the committed one but for the CSV's hash (its last bits are the platform's)."""
    import hashlib
    import json

    new, old = json.loads(Path(new_json).read_text()), json.loads(Path(committed_json).read_text())
    new_hash, old_hash = new.pop("csv_sha256"), old.pop("csv_sha256")
    assert new == old, [k for k in set(new) | set(old) if new.get(k) != old.get(k)]
    csv_text = (Path(new_json).parent / new["csv"]).read_bytes()
    assert new_hash == hashlib.sha256(csv_text).hexdigest(), "the new JSON's csv_sha256 is not its CSV's"
    assert len(old_hash) == 64


# ------------------------------------------------------------------------- controllability cases
def random_ams(k: int, m: int, seed: int) -> AttainableMomentSet:
    """A random zonotope with asymmetric limits and its origin at a random interior point."""
    rng = np.random.default_rng(seed)
    B = rng.standard_normal((k, m))
    u_min = -rng.random(m) - 0.05
    u_max = rng.random(m) + 0.1
    origin = B @ (u_min + (u_max - u_min) * rng.uniform(0.3, 0.7, m))
    return AttainableMomentSet(B, u_min, u_max, origin=origin)


def random_cloud(k: int, p: int, seed: int, spread: float = 0.8) -> np.ndarray:
    """p random points around the origin (the origin itself is row 0)."""
    rng = np.random.default_rng(seed)
    return np.vstack([np.zeros(k), spread * rng.standard_normal((p - 1, k)) * rng.uniform(0.3, 1.0, k)])


def box_ams(half: np.ndarray) -> AttainableMomentSet:
    """The box ``|x_i| <= half_i`` as an AMS (B = diag(half), u in [-1, 1]), origin 0: facets ±e_i, offsets half_i."""
    k = half.size
    return AttainableMomentSet(np.diag(half), -np.ones(k), np.ones(k))


def box_corners(half: np.ndarray) -> np.ndarray:
    """The 2^k corners of the box ``|x_i| <= half_i``, shape (2^k, k)."""
    import itertools

    return np.array(list(itertools.product(*[(-h, h) for h in half])))


class OneCoefficient:
    """Aerodynamics with one constant body-axis coefficient (index 0..5 of C_X, C_Y, C_Z, C_l, C_m, C_n), the other five zero."""

    def __init__(self, index: int, value: float) -> None:
        self.index, self.value = index, value

    def coefficients(self, alpha_rad, beta_rad):
        out = np.zeros((np.asarray(alpha_rad).size, 6))
        out[:, self.index] = self.value
        return out


def corner_case():
    """quad4 with a reference geometry (S_ref = 0.1 m², s = 0.8 m, c̄ = 0.25 m) and requirements on the 8 corners of the
    ±(8, 8, 3) m/s envelope, attitudes ±20° (n_Φ = n_Θ = 2, no overshoot), grid 6 x 6 x 12.

    Every corner has V² = 137 m²/s² and q = ½ ρ V² = 83.9125 Pa, so with :class:`OneCoefficient` every force and
    moment is the same at every point and every number of the analysis can be written down.

    Returns
    -------
    plant : Plant
    requirements : Requirements
    """
    from dataclasses import replace

    from alloc.aircraft import load_plant
    from alloc.aircraft.plant import Aero
    from alloc.controllability.requirements import Requirements

    plant = replace(load_plant("quad4"), aero=Aero(0.1, 0.8, 0.25, None, None, None, None, ()))
    req = Requirements(velocity_counts=(2, 2, 2), n_phi=2, n_theta=2, overshoot_phi_rad=0.0, overshoot_theta_rad=0.0,
                       n_beta=(6, 6, 12))
    return plant, req


@pytest.fixture
def rolling():
    """The corner case with C_l = 0.2: every non-hover point needs ṗ = -89.5067 rad/s²; the trim is level.

    Built for each test (0.05 s), so each test itself calls the code it judges (which mutation testing,
    mapping tests to the functions they call, relies on)."""
    from alloc.controllability.rms import analyse

    plant, req = corner_case()
    return analyse(plant, req, aero=OneCoefficient(3, 0.2))


@pytest.fixture(scope="session")
def evtol8_rms():
    """The reference vehicle's RMS analysis with the paper's requirements (four channels, 12 x 12 x 24 grid)."""
    from alloc.aircraft import load_plant
    from alloc.controllability.rms import analyse

    return analyse(load_plant("evtol8"))


@pytest.fixture(scope="session")
def evtol8(evtol8_rms):
    """``(result, maneuver limits (k,), channel scales (k,))`` of :func:`evtol8_rms`, in channel order."""
    req = evtol8_rms.requirements
    limits = np.array([req.maneuver[c] for c in evtol8_rms.channels])
    scales = np.array([req.scales[c] for c in evtol8_rms.channels])
    return evtol8_rms, limits, scales


# ------------------------------------------------------------------------- triangulated sets
def hull_triangles_of(ams: AttainableMomentSet, **options: str) -> np.ndarray:
    """The set's qhull triangulation for the paper's solver, relative to its origin (``hull_triangles`` options)."""
    from alloc.geometry.triangulation import hull_triangles

    return hull_triangles(ams.B, ams.u_min, ams.u_max, ams.origin, **options)

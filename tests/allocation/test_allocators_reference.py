"""The reference aircraft of data/sets against the values published with them.

Sources (also in each JSON file's "source" key):

* F-18 HARV (Bordignon PhD thesis, Example 5-2, as in QCAT 1.2.1 vview_demo.m case 5):
  the pseudo-inverse reaches 13.7 % of the AMS volume (vview_demo's comment "Ok, same result (13.7%)").
* ADMIRE (Härkegård PhD thesis, Sec 10.4, as in QCAT vview_demo.m case 4): no published ratio was found;
  the numbers here are checked against independent computations only.
* Hexacopter PNPNPN in Du, Quan, Yang & Cai's layout (JGCD 2015): with any one rotor failed the hover
  point is on the boundary of the AMS (ACAI = 0, uncontrollable), as Du et al. report for this layout.
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest
from acai_reference import du_published
from numpy.testing import assert_allclose

from alloc import AttainableMomentSet
from alloc.allocation import acai, coverage
from alloc.runtime.files import load_set

SETS = Path(__file__).resolve().parents[2] / "data" / "sets"


def load(name: str) -> tuple[AttainableMomentSet, dict]:
    path = SETS / f"{name}.json"
    return load_set(path), json.loads(path.read_text(encoding="utf-8"))


def hull_volume(ams: AttainableMomentSet) -> float:
    """Volume of the convex hull of the 2^m corner images (independent of the zonotope formula)."""
    from scipy.spatial import ConvexHull

    corners = np.array(list(itertools.product(*zip(ams.u_min, ams.u_max)))) @ ams.B.T
    return float(ConvexHull(corners).volume)


def test_f18_harv_pinv_ratio_is_published_13_7_percent():
    """Bordignon (1996) Example 5-2 / QCAT vview_demo: pinv reaches 13.7 % of the AMS (3 significant digits)."""
    ams, data = load("f18_harv")
    assert (ams.k, ams.m) == (3, 10)
    assert data["published"]["pinv_volume_ratio"] == 0.137
    res = coverage(ams, "pinv")
    assert res.exact
    assert abs(res.ratio - 0.137) <= 5e-4, res.ratio
    assert_allclose(ams.volume, hull_volume(ams), rtol=1e-10)


def test_f18_harv_linear_region_by_sampling():
    """The exact linear-region volume against a plain count of uniform points in the AMS bounding box (4 SE)."""
    ams, _ = load("f18_harv")
    P = np.linalg.pinv(ams.B)
    rng = np.random.default_rng(0)
    hi = ams.support(np.eye(3))
    lo = -ams.support(-np.eye(3))
    x = rng.uniform(lo, hi, size=(400_000, 3))
    in_ams = ams.contains(x)
    u = x @ P.T
    in_lin = np.all((u >= ams.u_min) & (u <= ams.u_max), axis=1)
    share = np.count_nonzero(in_lin) / np.count_nonzero(in_ams)
    se = np.sqrt(share * (1 - share) / np.count_nonzero(in_ams))
    assert abs(share - coverage(ams, "pinv").ratio) <= 4 * se


def test_admire_set_and_volume():
    """ADMIRE (Härkegård thesis Sec 10.4 via QCAT): limits in degrees as published; zonotope volume = qhull volume."""
    ams, data = load("admire")
    assert_allclose(ams.u_min, np.radians(data["u_min_deg"]), rtol=0, atol=0)
    assert data["u_min_deg"] == [-55.0, -30.0, -30.0, -30.0] and data["u_max_deg"] == [25.0, 30.0, 30.0, 30.0]
    assert_allclose(ams.volume, hull_volume(ams), rtol=1e-12)
    ratio = coverage(ams, "pinv").ratio
    assert 0.0 < ratio < 1.0


def test_hexacopter_du_healthy_and_one_rotor_failed():
    """PNPNPN hexacopter: positive ACAI healthy (equal to Du et al.'s published algorithm); 0 with any one rotor failed."""
    ams, data = load("hexacopter_du")
    hover = np.asarray(data["origin"])
    healthy = acai(ams)
    assert healthy > 0.0
    assert_allclose(healthy, du_published(ams.B, ams.u_min, ams.u_max, hover), rtol=1e-12)
    assert_allclose(acai(ams, convention="du"), healthy, rtol=1e-12)
    assert data["published"]["acai_one_rotor_failed"] == 0.0
    for i in range(6):
        u_max = ams.u_max.copy()
        u_max[i] = 0.0
        failed = AttainableMomentSet(ams.B, ams.u_min, u_max)  # origin 0: a vertex, inside
        for convention in ("alloc", "du"):
            value = acai(failed, point=hover, convention=convention)
            assert abs(value) <= 1e-12 * failed.size, (i, convention, value)


@pytest.mark.parametrize("name", ["admire", "f18_harv", "hexacopter_du"])
def test_reference_files_cite_sources(name):
    _, data = load(name)
    assert "source" in data and len(data["source"]) > 40
    assert len(data["channels"]) == len(data["B"])

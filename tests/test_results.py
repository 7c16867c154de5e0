"""The one result convention (:mod:`alloc._result`): null policy, timings beside the science, npz, repr, statuses."""

from __future__ import annotations

import dataclasses
import importlib
import io
import json
import math
import pkgutil
import zipfile

import numpy as np
import pytest
from conftest import random_set
from numpy.testing import assert_array_equal

import alloc
from alloc._result import STATUS_MEANINGS, Result, jsonable
from alloc.allocation import allocate, coverage, direct_allocation
from alloc.rays import solve_rays

#: Class-name endings that mark a result type: every class so named in the package is a :class:`Result`.
RESULT_SUFFIXES = ("Result", "Report", "Analysis", "Study")


def _all_classes():
    for info in pkgutil.walk_packages(alloc.__path__, "alloc."):
        if info.name.startswith("alloc.cli") or info.name.endswith("__main__"):
            continue
        module = importlib.import_module(info.name)
        for obj in vars(module).values():
            if isinstance(obj, type) and obj.__module__ == module.__name__:
                yield obj


def _walk(value, path=""):
    if isinstance(value, dict):
        for k, v in value.items():
            assert isinstance(k, str), f"{path}: key {k!r} is not a str"
            yield from _walk(v, f"{path}.{k}")
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _walk(v, f"{path}[{i}]")
    else:
        yield path, value


def _check_convention(res: Result) -> dict:
    """What every result owes: JSON-ready values, no NaN, timings only under 'timings', a short repr, an npz."""
    data = res.to_dict()
    for path, value in _walk(data):
        assert value is None or type(value) in (bool, int, float, str), f"{path}: {type(value).__name__}"
        assert not (isinstance(value, float) and math.isnan(value)), f"{path} is NaN: missing values are None"
    science = res.to_dict(timings=False)
    assert "timings" not in science and "seconds" not in science, "a wall time sits inside the science"
    if res.timings:
        assert data["timings"] == res.timings and data == science | {"timings": res.timings}
    text = repr(res)
    assert text.startswith(type(res).__name__ + "(") and len(text) < 400 and "\n" not in text
    buf = io.BytesIO()
    res.to_npz(buf)
    buf.seek(0)
    with zipfile.ZipFile(buf) as z:
        assert all(i.compress_type == zipfile.ZIP_DEFLATED for i in z.infolist())
    buf.seek(0)
    with np.load(buf, allow_pickle=False) as z:  # no pickles: every array reads back without them
        assert z.files and all(z[name].dtype.kind != "O" for name in z.files)
    return data


def test_jsonable_applies_the_null_policy():
    value = {"a": np.array([1.0, np.nan, np.inf]), 2: (np.float32(0.5), np.int64(3), np.bool_(True)), "s": None}
    assert jsonable(value) == {"a": [1.0, None, math.inf], "2": [0.5, 3, True], "s": None}
    assert jsonable(float("-inf")) == -math.inf and jsonable(float("nan")) is None
    with pytest.raises(TypeError, match="cannot write set"):
        jsonable({1, 2})


def test_every_result_class_follows_the_convention():
    """Every class named like a result is a Result, declared with repr=False (the summary repr), frozen."""
    found = [c for c in _all_classes() if c.__name__.endswith(RESULT_SUFFIXES) and c is not Result]
    assert len(found) >= 15
    for cls in found:
        assert issubclass(cls, Result), f"{cls.__module__}.{cls.__name__} is not an alloc._result.Result"
        assert dataclasses.is_dataclass(cls) and cls.__dataclass_params__.frozen, cls.__name__
        assert not cls.__dataclass_params__.repr, f"{cls.__name__}: declare it repr=False, so repr is the summary"
        for name in cls._timing_fields + cls._summary_fields:
            assert hasattr(cls, name) or name in {f.name for f in dataclasses.fields(cls)}, f"{cls.__name__}.{name}"


def test_status_vocabulary_is_one():
    """Every kind's status tuple draws from the one vocabulary, with one meaning per word."""
    from alloc.aircraft.trim import TRIM_STATUSES
    from alloc.allocation.result import STATUSES as ALLOCATOR_STATUSES
    from alloc.controllability.verdicts import Verdict
    from alloc.rays.lp._problem import STATUSES as LP_STATUSES

    for kind in (LP_STATUSES, ALLOCATOR_STATUSES, TRIM_STATUSES, ("scaled",)):
        assert set(kind) <= set(STATUS_MEANINGS), set(kind) - set(STATUS_MEANINGS)
    assert {Verdict("controllable", v, {}, None if v is not None else "r").word for v in (True, False, None)} <= set(STATUS_MEANINGS)


def test_ray_and_allocation_results():
    ams = random_set(3, 6, seed=4)
    d = np.random.default_rng(1).normal(size=(20, 3))
    for method in ("hrep", "lp:highs"):
        res = solve_rays(ams, d, method=method)
        data = _check_convention(res)
        assert data["status"] == res.status.tolist() and set(res.status) <= set(STATUS_MEANINGS)
        assert repr(res) == f"RayResult(method='{method}', n=20, n_optimal=20)"
    lp = solve_rays(ams, d, method="lp:highs")
    assert len(lp.timings["seconds"]) == 20 and "seconds" not in lp.to_dict(timings=False)
    direct = direct_allocation(ams, d * 0.3)
    _check_convention(direct)
    # One meaning of achieved: relative to the origin, in direct allocation as in every allocator.
    wls = allocate(ams, d * 0.3, method="wls")
    _check_convention(wls)
    for res in (direct, wls):
        np.testing.assert_allclose(res.u @ ams.B.T - ams.origin, res.achieved, atol=1e-12 * ams.size)
    cov = coverage(ams, "pinv", n_directions=200, seed=0)
    _check_convention(cov)


def test_a_failed_ray_is_null_in_the_dictionary():
    """A NaN λ (a failed solve) is written as None, the status says why; an infinite λ stays a value."""
    ams = random_set(3, 5, seed=2)
    res = solve_rays(ams, np.eye(3), method="hrep")
    scale = res.scale.copy()
    scale[0], scale[1] = np.nan, np.inf
    status = res.status.copy()
    status[0] = "failed"
    broken = dataclasses.replace(res, scale=scale, status=status)
    data = broken.to_dict()
    assert data["scale"][0] is None and data["scale"][1] == math.inf and data["status"][0] == "failed"
    json.dumps(data["scale"][0:1], allow_nan=False)
    buf = io.BytesIO()
    broken.to_npz(buf)
    buf.seek(0)
    with np.load(buf) as z:
        assert_array_equal(z["scale"], scale) and z["status"].dtype.kind == "U"


def test_npz_to_a_path_keeps_its_name(tmp_path):
    ams = random_set(3, 5, seed=3)
    res = allocate(ams, np.zeros((2, 3)), method="pinv")
    res.to_npz(tmp_path / "r.bin")
    assert (tmp_path / "r.bin").exists() and not (tmp_path / "r.bin.npz").exists()
    with np.load(tmp_path / "r.bin") as z:
        assert_array_equal(z["u"], res.u) and float(z["timings_seconds"]) == res.seconds


def test_rms_result_timings_sit_beside_the_science(evtol8_rms):
    res = evtol8_rms
    data = _check_convention(res)
    assert data["timings"] == dict(res.seconds) and "seconds" not in data
    assert "min_margin=" in repr(res) and "directions" not in repr(res).split("(")[1].split("=")[0]

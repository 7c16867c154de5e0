"""Runs estimated past the time limit are refused before they start, with the estimate and how it was made."""

from __future__ import annotations

import pytest
from conftest import assert_message

from alloc.cli import main
from alloc.errors import InputError, SettingError
from alloc.rays import estimate
from alloc.runtime import budget


@pytest.mark.parametrize("text", ["0", "-5", "inf", "nan", "soon"])
def test_an_unusable_limit_names_the_variable(monkeypatch, text):
    monkeypatch.setenv("ALLOC_TIME_LIMIT_S", text)
    with pytest.raises(SettingError) as info:
        budget.time_limit_s()
    assert_message(info, "ALLOC_TIME_LIMIT_S", "positive number of seconds", f"'{text}'")


def test_the_limit_and_the_refusal(monkeypatch):
    monkeypatch.delenv("ALLOC_TIME_LIMIT_S", raising=False)
    assert budget.time_limit_s() == budget.DEFAULT_TIME_LIMIT_S == 1800.0
    budget.require_time("x", 1800.0, how="h", advice="a")  # exactly the limit: allowed
    with pytest.raises(InputError) as info:
        budget.require_time("the study", 2000.0, how="by 2 grids", advice="say --yes to run it")
    assert_message(info, "the study", "33.3 min", "(by 2 grids)", "30 min", "ALLOC_TIME_LIMIT_S", "say --yes to run it")
    budget.require_time("x", 1e9, how="h", advice="a", allowed=True)  # --yes
    monkeypatch.setenv("ALLOC_TIME_LIMIT_S", "7200")
    with pytest.raises(InputError, match=r"about 64 h \(h\), more than the 2 h"):
        budget.require_time("x", 64 * 3600, how="h", advice="a")


def test_calibration_scales_the_measured_time_per_item(monkeypatch):
    clock = iter([10.0, 10.5])  # 0.5 s for the calibration
    monkeypatch.setattr(budget.time, "perf_counter", lambda: next(clock))
    done = []
    assert budget.calibrated_seconds(done.append, 1000, calibration=20) == pytest.approx(0.5 / 20 * 1000, rel=1e-15)
    assert done == [20]
    clock = iter([0.0, 1.0])
    assert budget.calibrated_seconds(done.append, 3, calibration=20) == 1.0 and done[-1] == 3  # never more than the run


def test_the_bound_settles_small_runs_without_timing_anything(monkeypatch):
    from alloc import AttainableMomentSet

    ams = AttainableMomentSet([[1.0, 0, 0.5], [0, 1.0, 0.5]], [-1.0] * 3, [1.0] * 3)
    monkeypatch.setattr(budget, "calibrated_seconds", lambda *a, **k: pytest.fail("timed a run the bound settles"))
    seconds, how = estimate.lp_seconds(ams, 10_000, ["hrep", "lp:highs", "scipy"])
    assert seconds == 10_000 * 2 * estimate.SLOWEST_LP_S and how == "bound: 5 ms per LP"


def test_past_the_bound_each_lp_method_is_timed_and_geometric_ones_are_not(monkeypatch):
    from alloc import AttainableMomentSet

    ams = AttainableMomentSet([[1.0, 0, 0.5], [0, 1.0, 0.5]], [-1.0] * 3, [1.0] * 3)
    calls = []
    monkeypatch.setattr(budget, "calibrated_seconds", lambda work, n, *, calibration: calls.append((n, calibration)) or 7.0)
    seconds, how = estimate.lp_seconds(ams, 10_000_000, ["hrep", "triangles", "lp:highs", "scipy"], calibration=40)
    assert seconds == 14.0 and calls == [(10_000_000, 40)] * 2 and how == "from 40 directions timed here per LP method"


def test_verify_refuses_fifty_million_lps_in_one_line_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "v"
    assert main(["verify", "--directions", "10000000", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert "10,000,000 directions (50,000,000 LPs) would take about" in err and "pass --yes to run it" in err
    assert not out.exists()

"""A comparison too large for memory is refused before any work, and its estimate bounds the measured peak."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
from conftest import assert_message

from alloc import AttainableMomentSet
from alloc.allocation import compare_allocators
from alloc.allocation.compare import COMPARE_FIXED_BYTES, compare_bytes
from alloc.cli import main
from alloc.errors import InputError
from alloc.runtime import memory
from alloc.runtime.files import load_set

METHODS = ["pinv-clip", "wls", "cgi", "direct"]


def _peak(ams, n_demands, n_directions):
    tracemalloc.start()
    try:
        compare_allocators(ams, methods=METHODS, n_demands=n_demands, n_directions=n_directions, n_angles=8)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.mark.parametrize(("case", "n_demands", "n_directions"), [("admire", 6000, 60), ("random-4x12", 600, 600)])
def test_the_estimate_bounds_the_measured_peak_and_its_growing_part_is_within_eight_times_it(case, n_demands, n_directions):
    """tracemalloc's peak of a comparison (demands-heavy and coverage-heavy) against compare_bytes' estimate."""
    if case.startswith("random"):
        rng = np.random.default_rng(5)
        ams = AttainableMomentSet(rng.normal(size=(4, 12)), -np.ones(12), np.ones(12))
    else:
        ams = load_set(case)
    peak = _peak(ams, n_demands, n_directions)
    per_demand, per_direction = compare_bytes(ams.k, ams.m, n_demands, n_directions, len(METHODS))
    growing = n_demands * per_demand + n_directions * per_direction
    assert peak <= COMPARE_FIXED_BYTES + growing and growing <= 8 * peak, (peak, growing)


def test_an_oversized_comparison_is_refused_in_one_line_before_any_work(monkeypatch, capsys, tmp_path):
    monkeypatch.setattr(memory, "available_memory", lambda: 8 * 1024**3)
    with pytest.raises(InputError) as info:
        compare_allocators(load_set("admire"), n_directions=20_000_000)
    assert_message(info, "10,000 demands", "20,000,000 coverage directions", "bytes per demand", "per direction", "8.59 GB available")
    out = tmp_path / "c"
    assert main(["compare", "--set", "admire", "--demands", "100000000", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "100,000,000 demands" in err and not out.exists()

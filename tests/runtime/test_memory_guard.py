"""Requests too large for memory are refused before any work, with the numbers (one line, exit 2 on the command line)."""

from __future__ import annotations

import pytest

from alloc.cli import main
from alloc.errors import InputError
from alloc.runtime import memory


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["verify", "--directions", "100000000"], r"100,000,000 directions needs about .* GB of memory"),
        (["uncertainty", "--samples", "100000000"], r"100,000,000 samples needs about .* GB"),
        (["trim", "--counts", "100000", "100000", "10"], r"counts \[100000, 100000, 10\] \(100,000,000,000 grid points\) needs"),
        (["rms", "--n-beta", "1000", "1000", "1000"], r"1,000,000,000 query directions needs about 400 GB"),
        (["aero", "build", "--step-deg", "0.001"], r"step_deg 0.001 \(64,800,540,001 table cells\) needs"),
    ],
)
def test_oversized_requests_are_one_line_before_any_stage(tmp_path, capsys, argv, message):
    out = tmp_path / ("o.csv" if argv[0] in ("trim", "aero") else "o")
    assert main(argv + ["--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("alloc: error: "), err
    import re

    assert re.search(message, err) and "available here" in err
    assert not out.exists()


def test_the_limit_is_half_of_the_available_memory(monkeypatch):
    monkeypatch.setattr(memory, "available_memory", lambda: 1_000_000)
    memory.require_memory("x", 1_000, 500, advice="less")  # exactly half: allowed
    with pytest.raises(InputError, match=r"x needs about 0.0005 GB of memory \(1001 x 500 bytes\), more than half of the 0.001 GB available here: less"):
        memory.require_memory("x", 1_001, 500, advice="less")
    assert memory.available_memory() == 1_000_000

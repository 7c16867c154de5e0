"""Progress of long stages: a labelled bar on a terminal, a start and a done line elsewhere, nothing when quiet."""

from __future__ import annotations

import io
import itertools

import pytest

from alloc._helpers import format_duration
from alloc.errors import InputError
from alloc.runtime.executor import make_executor
from alloc.runtime.progress import Stage


class Terminal(io.StringIO):
    """A text stream that says it is a terminal."""

    def isatty(self) -> bool:
        return True


def ticking(step: float):
    """A fake clock advancing ``step`` seconds per reading."""
    counter = itertools.count()
    return lambda: step * next(counter)


def test_lines_mode_writes_a_start_and_a_done_line_with_count_and_elapsed():
    stream = io.StringIO()
    with Stage("Monte Carlo samples", 3, unit="sample", stream=stream, clock=ticking(1.5)) as stage:
        assert stage.mode == "lines"
        for _ in range(3):
            stage.update(1)
    assert stream.getvalue().splitlines() == [
        "alloc: Monte Carlo samples: 3 samples, started",
        "alloc: Monte Carlo samples: done, 3 samples in 1.5 s",
    ]


def test_lines_mode_says_one_unit_in_the_singular_and_takes_a_plural():
    stream = io.StringIO()
    with Stage("study rows", 1, unit="row", stream=stream, clock=ticking(0.25)) as stage:
        stage.update()
    with Stage("LP solves", 2_000, unit="LP", units="LPs", stream=stream, clock=ticking(75.0)) as stage:
        stage.update(2_000)
    assert stream.getvalue().splitlines() == [
        "alloc: study rows: 1 row, started",
        "alloc: study rows: done, 1 row in 0.25 s",
        "alloc: LP solves: 2,000 LPs, started",
        "alloc: LP solves: done, 2,000 LPs in 1 min 15 s",
    ]


def test_a_stage_that_raised_writes_no_done_line():
    stream = io.StringIO()
    with pytest.raises(RuntimeError, match="boom"), Stage("failure cases", 8, unit="case", stream=stream) as stage:
        stage.update(2)
        raise RuntimeError("boom")
    assert stream.getvalue() == "alloc: failure cases: 8 cases, started\n"


def test_quiet_and_empty_stages_write_nothing():
    stream = Terminal()
    with Stage("LP solves", 10, unit="LP", quiet=True, stream=stream) as stage:
        stage.update(10)
    assert stage.mode == "off"
    with Stage("LP solves", 0, unit="LP", stream=io.StringIO()) as empty:
        pass
    assert empty.mode == "off" and stream.getvalue() == ""


def test_bar_on_a_terminal_is_labelled_with_the_stage_and_its_unit(monkeypatch):
    monkeypatch.delenv("CI", raising=False)
    stream = Terminal()
    with Stage("Monte Carlo samples", 3, unit="sample", stream=stream) as stage:
        assert stage.mode == "bar"
        stage.update(3)
    text = stream.getvalue()
    assert "Monte Carlo samples:" in text and "/3 " in text and "sample/s" in text
    assert "LP" not in text and "alloc:" not in text  # no plain lines beside a bar


def test_ci_gets_plain_lines_even_on_a_terminal(monkeypatch):
    monkeypatch.setenv("CI", "true")
    stream = Terminal()
    with Stage("failure cases", 2, unit="case", stream=stream, clock=ticking(0.5)) as stage:
        stage.update(2)
    assert stage.mode == "lines"
    assert stream.getvalue().splitlines()[-1] == "alloc: failure cases: done, 2 cases in 0.5 s"


def test_unknown_total_counts_without_a_size():
    stream = io.StringIO()
    with Stage("optimizer evaluations", None, unit="evaluation", stream=stream, clock=ticking(2.0)) as stage:
        stage.update(5)
    assert stream.getvalue().splitlines() == [
        "alloc: optimizer evaluations: started",
        "alloc: optimizer evaluations: done, 5 evaluations in 2 s",
    ]


def test_update_is_the_progress_callback_of_an_executor_map():
    """``Stage.update`` counts the items an executor's map reports, whatever the chunking."""
    stream = io.StringIO()
    with make_executor("serial") as ex, Stage("samples", 7, unit="sample", stream=stream) as stage:
        assert ex.map(abs, range(-3, 4), progress=stage.update) == [3, 2, 1, 0, 1, 2, 3]
    assert stage.count == 7 and "done, 7 samples in" in stream.getvalue()


@pytest.mark.parametrize(
    "kwargs,pattern",
    [
        ({"desc": "", "total": 1, "unit": "LP"}, r"desc must be a non-empty string; got ''"),
        ({"desc": "x", "total": -1, "unit": "LP"}, r"total must be an integer >= 0 or None; got -1"),
        ({"desc": "x", "total": 1.5, "unit": "LP"}, r"total must be an integer >= 0 or None; got 1.5"),
        ({"desc": "x", "total": 1, "unit": ""}, r"unit must be a non-empty string"),
        ({"desc": "x", "total": 1, "unit": "LP", "mode": "loud"}, r"mode must be one of auto, bar, lines, off; got 'loud'"),
    ],
)
def test_bad_arguments_are_named(kwargs, pattern):
    with pytest.raises(InputError, match=pattern):
        Stage(**kwargs)


@pytest.mark.parametrize("seconds,text", [(0.0123, "0.0123 s"), (31.44, "31.4 s"), (245.0, "4 min 05 s"), (3725.0, "1 h 02 min")])
def test_format_seconds(seconds, text):
    assert format_duration(seconds, "clock") == text

"""Benchmark suite of :mod:`alloc` (``pytest bench``); see ``bench/report.py`` for the table."""

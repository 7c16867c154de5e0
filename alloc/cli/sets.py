"""``alloc sets``: list the built-in sets and plants."""

from __future__ import annotations

import argparse
import json

from ._emit import Report, emit

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``alloc sets`` and its options to the command's sub-parsers."""
    p = sub.add_parser("sets", help="list the built-in sets and plants")
    return p


def run(args: argparse.Namespace) -> int:
    """Run ``alloc sets`` with parsed arguments; returns the exit status.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``alloc sets``; the command has no options of
        its own and does not read them.

    Returns
    -------
    int
        Always 0.
    """
    from ..runtime.data import (
        builtin_plants,
        builtin_set_path,
        builtin_sets,
        plant_path,
    )
    from ..runtime.files import read_toml

    lines = []
    for name in builtin_sets():
        path = builtin_set_path(name)
        data = json.loads(path.read_text(encoding="utf-8"))
        lines.append(f"{name}: {data.get('description', '')}\n    {path}")
    for name in builtin_plants():
        path = plant_path(name)
        data = read_toml(path, "plant")
        lines.append(f"plant {name}: {data.get('description', '')}\n    {path}")
    return emit(Report(lines=lines), None)

"""The text of the files the commands write: JSON with one non-finite policy, CSV, and per-row columns as either."""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Mapping, Sequence

import numpy as np

__all__ = ["columns_rows", "csv_text", "dumps", "json_default", "report_json", "rows_text"]


def json_default(obj: object) -> object:
    """The JSON value of a numpy scalar or array (``json.dumps``'s ``default``); anything else is a TypeError."""
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"cannot write {type(obj).__name__} as JSON")


def dumps(data: object) -> str:
    """JSON text of ``data`` with no string or non-standard token standing for a number.

    NaN and ±infinity become ``null``; where any infinity was written as
    null, a top-level ``"non_finite"`` object names each one's path and what it
    was (``{"scale[3]": "+inf"}``), so a null says why it is one.
    """
    infinite: dict[str, str] = {}

    def clean(x: object, path: str) -> object:
        if isinstance(x, float) and not math.isfinite(x):
            if not math.isnan(x):
                infinite[path] = "+inf" if x > 0 else "-inf"
            return None
        if isinstance(x, dict):
            return {k: clean(v, f"{path}.{k}" if path else str(k)) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v, f"{path}[{i}]") for i, v in enumerate(x)]
        return x

    out = clean(json.loads(json.dumps(data, default=json_default)), "")
    if infinite and isinstance(out, dict):
        out["non_finite"] = {"note": "these values were infinite, which JSON cannot hold; each is written as null"} | infinite
    return json.dumps(out, indent=2) + "\n"


def report_json(data: Mapping[str, object]) -> str:
    """:func:`dumps` of a report with its :func:`~alloc.cli._provenance.provenance` added under ``"provenance"``."""
    from ._provenance import provenance

    return dumps(dict(data) | {"provenance": provenance()})


def csv_text(rows: Sequence[Sequence[object]]) -> str:
    """CSV text of ``rows`` (the first is the header), ``\\n`` line ends; floats as ``repr``, None as an empty cell."""
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue()


def columns_rows(columns: Mapping[str, np.ndarray]) -> list[list[object]]:
    """Per-row columns as CSV rows: a header, then one row per entry; a column ``(n, j)`` becomes ``name_0 .. name_{j-1}``."""
    header: list[object] = []
    table = []
    for name, col in columns.items():
        col = np.asarray(col)
        if col.ndim == 1:
            header.append(name)
            table.append(col[:, None])
        else:
            header += [f"{name}_{j}" for j in range(col.shape[1])]
            table.append(col)
    return [header] + [[v for part in row for v in part] for row in zip(*[t.tolist() for t in table])]


def rows_text(columns: Mapping[str, np.ndarray], kind: str, extra: Mapping[str, object] | None = None) -> str:
    """Per-row results as CSV or JSON text.

    Parameters
    ----------
    columns : dict of str to ndarray
        One entry per column, ``(n,)`` or ``(n, j)`` (written as ``name_0 .. name_{j-1}``
        in CSV).  Object arrays may hold None: ``null`` in JSON, an empty cell in CSV.
    kind : {"csv", "json"}
        The format.
    extra : dict, optional
        Further JSON fields (a ``convention``, ``units``, notes) written before the columns; CSV has no room for them.
    """
    if kind == "json":
        return dumps(dict(extra or {}) | {name: np.asarray(col).tolist() for name, col in columns.items()})
    return csv_text(columns_rows(columns))

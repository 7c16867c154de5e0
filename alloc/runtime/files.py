"""Reading set, direction and demand files; the writer of results (:class:`AtomicWriter`, from
:mod:`alloc.runtime.output_set`) is exported here too.

Set files are JSON: ``{"B": [[...]], "u_min": [...], "u_max": [...], "origin": [...]}``
(``origin`` optional), MATLAB ``.mat`` or CSV (:mod:`alloc.runtime.set_files`).  Direction and demand files are ``.json`` (a list of
rows, or ``{"directions": [...]}`` / ``{"demands": [...]}``), ``.csv`` (one row
per line, an optional header line) or ``.npy``.
"""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path

import numpy as np

from ..errors import AllocError, DataFileError, SettingError
from ..geometry.ams import AttainableMomentSet
from .output_set import STAGING_TAG, AtomicWriter, remove_stale_staging  # the writer lives beside its journal and lock

__all__ = [
    "STAGING_TAG",
    "AtomicWriter",
    "load_rows",
    "load_set",
    "read_toml",
    "remove_stale_staging",
]


def _read_json(path: Path, what: str) -> object:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DataFileError(f"{what} file {str(path)!r} does not exist") from None
    except (IsADirectoryError, PermissionError, UnicodeDecodeError) as exc:
        raise DataFileError(f"{what} file {str(path)!r} cannot be read: {exc.__class__.__name__}") from None
    try:
        return json.loads(text, parse_int=_json_int)
    except json.JSONDecodeError as exc:
        raise DataFileError(f"{what} file {str(path)!r} is not valid JSON: {exc.msg} at line {exc.lineno}") from None
    except RecursionError:
        raise DataFileError(f"{what} file {str(path)!r} is nested too deeply to be a table of numbers") from None
    except _HugeIntegerError as exc:
        raise DataFileError(f"{what} file {str(path)!r} holds the integer {exc.args[0]}, beyond float64's range (about 1.8e308)") from None


class _HugeIntegerError(ValueError):
    pass


def _json_int(text: str) -> int:
    """An integer of a JSON file, refused when no float64 can hold it (so that the message names the file)."""
    if len(text.lstrip("-")) > 308:
        raise _HugeIntegerError(text[:12] + f"... ({len(text.lstrip('-'))} digits)")
    return int(text)


def read_toml(path: Path, what: str) -> dict:
    """Parse the TOML file ``path``, or raise :class:`DataFileError` naming ``what`` file it is
    (see :func:`read_toml_with_sha256`)."""
    return read_toml_with_sha256(path, what)[0]


def read_toml_with_sha256(path: Path, what: str) -> tuple[dict, str]:
    """Parse a TOML file, or raise :class:`DataFileError` naming ``what`` file it is.

    Parameters
    ----------
    path : pathlib.Path
        The file (read as UTF-8).
    what : str
        What the file is (``"plant"``, ``"requirements"``), for the message.

    Returns
    -------
    dict
        The parsed tables.
    str
        The SHA-256 of the bytes parsed (hex), for provenance.

    Raises
    ------
    DataFileError
        A missing or unreadable file, or invalid TOML.
    """
    import hashlib
    import tomllib

    try:
        data = path.read_bytes()
        return tomllib.loads(data.decode("utf-8")), hashlib.sha256(data).hexdigest()
    except FileNotFoundError:
        raise DataFileError(f"{what} file {str(path)!r} does not exist") from None
    except tomllib.TOMLDecodeError as exc:
        raise DataFileError(f"{what} file {str(path)!r} is not valid TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFileError(f"{what} file {str(path)!r} cannot be read: {exc.__class__.__name__}") from None


def load_set(source: str | os.PathLike[str]) -> AttainableMomentSet:
    """Load an attainable moment set from a set file or by built-in name.

    Parameters
    ----------
    source : str or path-like
        A built-in set name (``alloc sets``: ``"rotor8"``, ``"admire"``, ...)
        or a set file: ``.json`` (``B``, ``u_min``, ``u_max``, optionally
        ``origin``), MATLAB ``.mat`` (``B`` with QCAT's ``umin``/``umax``,
        ``u_min``/``u_max`` or ``plim``) or ``.csv`` (a row per effector);
        see :mod:`alloc.runtime.set_files` and ``docs/file-formats.md``.

    Returns
    -------
    AttainableMomentSet
        With the file's ``channels`` and ``units`` when it gives them (else None).

    Raises
    ------
    DataFileError
        Missing file, malformed contents or missing keys.
    InputError
        Wrong shapes or values (from :class:`AttainableMomentSet`), with the
        file named in the message.
    """
    from .set_files import read_set_file, set_file_path

    path = set_file_path(source)
    contents = read_set_file(path)
    try:
        return AttainableMomentSet(contents.B, contents.u_min, contents.u_max, origin=contents.origin,
                                   channels=contents.channels, units=contents.units)
    except SettingError:
        raise  # the environment's fault, not the file's
    except AllocError as exc:
        raise type(exc)(f"set file {str(path)!r}: {exc}") from None


#: A CSV header cell: a name (a letter or underscore first), never a number that failed to parse.
_HEADER_CELL = r"[A-Za-z_][A-Za-z0-9_ .\-\[\]/()°²^*]*"


def _read_csv_rows(path: Path, what: str) -> list[list[float]]:
    """The numbers of a CSV file, row by row; a first line of names is a header; anything else that is not a number is an error.

    A UTF-8 byte-order mark is skipped.  The header is recognised only when
    every cell of the first line is a name (``n_z``, ``p_dot [rad/s^2]``);
    a first line with a number in it is data, so a typo in it (``1,0,x``) is
    reported, not dropped.
    """
    import re

    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFileError(f"{what} file {str(path)!r} cannot be read: {exc.__class__.__name__}") from None
    reader = csv.reader(io.StringIO(text))
    numbered = [(reader.line_num, row) for row in reader if row and any(cell.strip() for cell in row)]
    header = re.compile(_HEADER_CELL)
    if numbered and all(header.fullmatch(cell.strip()) for cell in numbered[0][1]):
        numbered = numbered[1:]
    rows = []
    for line, row in numbered:
        values = []
        for col, cell in enumerate(row, start=1):
            try:
                value = float(cell)
            except ValueError:
                raise DataFileError(
                    f"{what} file {str(path)!r}: line {line}, column {col} is {cell.strip()!r}, not a number"
                ) from None
            values.append(value)
        rows.append(values)
    return rows


def _first_text(value: object) -> str | None:
    """The first string (or bool) inside nested JSON lists, or None: numbers must be written as numbers."""
    stack = [value]
    while stack:
        item = stack.pop()
        if isinstance(item, (str, bytes, bool)):
            return str(item)
        if isinstance(item, (list, tuple)):
            stack.extend(reversed(item))
    return None


def load_rows(path: str | os.PathLike[str], *, what: str, key: str) -> np.ndarray:
    """Load a 2-D array of numbers (one row per direction or demand) from .json, .csv or .npy.

    Parameters
    ----------
    path : path-like
    what : str
        What the rows are, for messages ("directions", "demands").
    key : str
        The JSON key that may hold the rows (``{"directions": [...]}``).

    Returns
    -------
    ndarray, shape (n, k)
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if not path.exists():
        raise DataFileError(f"{what} file {str(path)!r} does not exist")
    if suffix == ".json":
        data = _read_json(path, what)
        if isinstance(data, dict):
            if key not in data:
                raise DataFileError(f"{what} file {str(path)!r} is a JSON object without the key {key!r}")
            data = data[key]
        rows = data
    elif suffix == ".csv":
        rows = _read_csv_rows(path, what)
    elif suffix == ".npy":
        try:
            rows = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise DataFileError(f"{what} file {str(path)!r} is not a readable .npy array: {exc}") from None
    else:
        raise DataFileError(f"{what} file {str(path)!r} has the ending {suffix or '(none)'!r}; expected .json, .csv or .npy")
    text = _first_text(rows)
    if text is not None:
        raise DataFileError(f"{what} file {str(path)!r} holds the text {text!r} where a number belongs; expected numbers")
    # before the conversion: a float conversion of complex values keeps their real parts (with a warning only)
    if isinstance(rows, np.ndarray) and rows.dtype.kind == "c":
        raise DataFileError(f"{what} file {str(path)!r} holds complex numbers (dtype {rows.dtype}); expected real numbers")
    try:
        arr = np.array(rows, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise DataFileError(f"{what} file {str(path)!r} must hold rows of numbers of equal length") from None
    if arr.ndim == 1 and arr.size:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[0] == 0:
        raise DataFileError(f"{what} file {str(path)!r} must hold a non-empty table (n rows x k columns); got shape {arr.shape}")
    return arr

"""Which aerodynamic model a plant is analysed with: a table chosen by the plant's geometry, never by its name.

:func:`aero_model` gives every plant its aerodynamics and says where they came
from (:class:`AeroSource`).  A plant with ``[aero]`` is always analysed with a
coefficient table of its own build-up (:func:`~alloc.aircraft.tables.build_table`,
the 2.5° grid, spline-interpolated), found by the fingerprint of the values
that make the table (:func:`~alloc.aircraft.tables.plant_fingerprint`: the
``[aero]`` geometry as the model uses it, the model's constants and version,
the grid; not the name):

1. ``"committed table"``: a table in the package's ``data/aero`` folder, under
   any name, whose JSON records the plant's fingerprint (``geometry_sha256``).
   So a renamed copy of ``evtol8.toml`` with unchanged geometry gets evtol8's
   committed table, bit for bit, and a changed copy that keeps
   ``name = "evtol8"`` does not.
2. ``"cached table"``: ``<cache>/aero/<fingerprint>.csv`` and ``.json`` in the
   user cache folder, used only when the JSON records the plant's fingerprint
   (recorded and recomputed from its model parameters) and the CSV's SHA-256
   is the one the JSON records; a truncated, changed or mismatching entry is
   ignored and rebuilt.
3. ``"built table"``: built now in memory (about 0.05 s) and written to the
   cache (atomically: two processes writing the same entry at once leave one
   complete, consistent entry); a cache folder that cannot be written only
   means no caching.

A plant without ``[aero]`` has no aerodynamics: kind ``"none"``,
:class:`~alloc.aircraft.trim.NoAero`.

The cache folder is ``platformdirs.user_cache_dir("alloc") / "aero"``; the
environment variable ``ALLOC_CACHE_DIR`` replaces ``user_cache_dir("alloc")``
(the tables go to ``$ALLOC_CACHE_DIR/aero``), and ``ALLOC_NO_CACHE=1`` (or
``cache=False``) neither reads nor writes the cache.

The fingerprint trusts :attr:`~alloc.aircraft.aero.BuildUpModel.parameters`
to hold everything the coefficients depend on, and the model's ``version`` (or
:data:`~alloc.aircraft.tables.FINGERPRINT_VERSION`) to change whenever the
coefficients of the same parameters change: a cached table is never
recomputed to check it.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import DataFileError, InputError
from .plant_model import Plant
from .trim import AeroModel, NoAero

if TYPE_CHECKING:
    from .tables import AeroTable

__all__ = ["CACHE_DIR_ENV", "KINDS", "NO_CACHE_ENV", "AeroSource", "aero_model", "cache_enabled", "cache_folder"]

#: The kinds of :class:`AeroSource`, in the order they are tried.
KINDS = ("none", "committed table", "cached table", "built table")
#: Environment variable replacing ``platformdirs.user_cache_dir("alloc")``.
CACHE_DIR_ENV = "ALLOC_CACHE_DIR"
#: Environment variable that turns the cache off (any value but empty, ``0``, ``false``, ``no``, ``off``).
NO_CACHE_ENV = "ALLOC_NO_CACHE"
#: The ``command`` recorded in a cache entry's JSON.
_CACHE_COMMAND = "alloc.aircraft.aero_source.aero_model (user cache; rebuilt on demand when missing or damaged)"
#: Tables parsed in this process, by the SHA-256 of their CSV text (a table is immutable).
_PARSED: OrderedDict[str, AeroTable] = OrderedDict()
_PARSED_MAX = 8


@dataclass(frozen=True)
class AeroSource:
    """Where a plant's aerodynamic model came from.

    Attributes
    ----------
    kind : str
        One of :data:`KINDS`: ``"none"`` (no ``[aero]``: all coefficients
        zero), ``"committed table"`` (shipped in the package's ``data/aero``),
        ``"cached table"`` (the user cache) or ``"built table"`` (built now).
    path : pathlib.Path or None
        The table's CSV file: the committed or cached file, or for a built
        table the cache file it was written to (None when it was not written,
        and for kind ``"none"``).
    csv_sha256 : str or None
        SHA-256 of the table's CSV text as :func:`~alloc.aircraft.tables.write_table`
        writes it (64 hex digits; also for a built table that was not written):
        equal hashes mean bitwise equal tables.  None for kind ``"none"``.
    fingerprint : str or None
        The plant's ``geometry_sha256`` (:func:`~alloc.aircraft.tables.plant_fingerprint`);
        None for kind ``"none"``.
    note : str or None
        Why the cache was not used or not written (disabled, not writable, an
        ignored damaged entry), else None.

    Raises
    ------
    InputError
        A kind not in :data:`KINDS`.
    """

    kind: str
    path: Path | None = None
    csv_sha256: str | None = None
    fingerprint: str | None = None
    note: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise InputError(f"kind must be one of {', '.join(repr(k) for k in KINDS)}; got {self.kind!r}")

    def to_dict(self) -> dict[str, str | None]:
        """JSON-ready: ``kind``, ``path`` (a string or None), ``csv_sha256``, ``fingerprint``, ``note``."""
        return {
            "kind": self.kind,
            "path": None if self.path is None else str(self.path),
            "csv_sha256": self.csv_sha256,
            "fingerprint": self.fingerprint,
            "note": self.note,
        }

    def describe(self) -> str:
        """One line for printing, e.g. ``aerodynamics: committed table data/aero/evtol8.csv (geometry sha256 0a6da23e…)``."""
        if self.kind == "none":
            return "aerodynamics: none (the plant has no [aero] section: all coefficients zero)"
        short = f"geometry sha256 {(self.fingerprint or '')[:8]}…"
        if self.kind == "committed table":
            name = "?" if self.path is None else f"data/aero/{self.path.name}"
            return f"aerodynamics: committed table {name} ({short})"
        if self.kind == "cached table":
            return f"aerodynamics: cached table {self.path} ({short})"
        where = f"written to the cache as {self.path}" if self.path is not None else "not cached"
        note = f": {self.note}" if self.note and self.path is None else ""
        return f"aerodynamics: table built now for this geometry ({short}), {where}{note}"


def cache_folder() -> Path:
    """The folder of cached tables: ``$ALLOC_CACHE_DIR/aero``, else ``platformdirs.user_cache_dir("alloc")/aero``.

    Returns
    -------
    pathlib.Path
        Not created, not checked (an unusable folder only means no caching).
    """
    root = os.environ.get(CACHE_DIR_ENV, "")
    if not root.strip():
        import platformdirs

        root = platformdirs.user_cache_dir("alloc")
    return Path(root).expanduser() / "aero"


def cache_enabled(cache: bool | None = None) -> bool:
    """Whether :func:`aero_model` reads and writes the cache.

    Parameters
    ----------
    cache : bool or None, optional
        True or False decides; None (default) follows ``ALLOC_NO_CACHE``:
        disabled unless it is unset, empty, ``0``, ``false``, ``no`` or ``off``.

    Returns
    -------
    bool

    Raises
    ------
    InputError
        ``cache`` neither a bool nor None.
    """
    if cache is not None and not isinstance(cache, bool):
        raise InputError(f"cache must be True, False or None (follow {NO_CACHE_ENV}); got {cache!r}")
    if cache is not None:
        return cache
    return os.environ.get(NO_CACHE_ENV, "").strip().lower() in ("", "0", "false", "no", "off")


def _sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _parsed(text: str, sha: str, source: str) -> AeroTable:
    """The table in a CSV text whose SHA-256 is ``sha``, parsed once per process."""
    from .tables import _parse_table

    table = _PARSED.get(sha)
    if table is None:
        table = _parse_table(text, source)
        _PARSED[sha] = table
        while len(_PARSED) > _PARSED_MAX:
            _PARSED.popitem(last=False)
    else:
        _PARSED.move_to_end(sha)
    return table


def _read_json(path: Path) -> dict:
    """A table's JSON as a dict; DataFileError naming the file when it is unreadable or not an object."""
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFileError(f"aero table JSON {str(path)!r} cannot be read: {exc.__class__.__name__}") from None
    except (json.JSONDecodeError, RecursionError) as exc:
        raise DataFileError(f"aero table JSON {str(path)!r} is not valid JSON: {exc}") from None
    if not isinstance(meta, dict):
        raise DataFileError(f"aero table JSON {str(path)!r} must hold a JSON object; got {type(meta).__name__}")
    return meta


def _csv_name(meta: dict, json_path: Path) -> str:
    """The CSV file named by a table's JSON (a plain file name beside it)."""
    name = meta.get("csv")
    if not isinstance(name, str) or not name.endswith(".csv") or Path(name).name != name or name in ("", ".csv"):
        raise DataFileError(f"aero table JSON {str(json_path)!r}: 'csv' must name a .csv file beside it; got {name!r}")
    return name


def _committed(fingerprint: str, plant_name: str) -> tuple[AeroTable, Path, str] | None:
    """The committed table recording ``fingerprint`` (a table named as the plant first, then by file name), or None.

    Raises
    ------
    DataFileError
        A committed JSON that is not valid, or a matching table whose CSV is
        not the one its JSON records (a damaged installation).
    """
    from ..runtime.data import data_folder

    folder = data_folder() / "aero"
    if not folder.is_dir():
        return None
    matches = []
    for json_path in sorted(folder.glob("*.json")):
        meta = _read_json(json_path)
        if meta.get("geometry_sha256") == fingerprint:
            matches.append((json_path.stem != plant_name, json_path.name, json_path, meta))
    if not matches:
        return None
    _, _, json_path, meta = min(matches, key=lambda m: m[:2])
    csv_path = json_path.parent / _csv_name(meta, json_path)
    from .tables import _read_table_text

    text = _read_table_text(csv_path)
    sha = _sha256(text)
    if sha != meta.get("csv_sha256"):
        raise DataFileError(
            f"committed aero table {str(csv_path)!r} is not the table its JSON {str(json_path)!r} describes "
            f"(its SHA-256 is {sha}, the JSON records {meta.get('csv_sha256')!r}): the installed data is damaged; "
            f"reinstall alloc or regenerate the files with {meta.get('command', 'alloc aero build')!r}"
        )
    return _parsed(text, sha, str(csv_path)), csv_path, sha


def _cached(folder: Path, fingerprint: str, counts: tuple[int, int]) -> tuple[AeroTable, Path, str] | str | None:
    """The cache entry of ``fingerprint``: (table, CSV path, its SHA-256), or why it is not used (str), or None (no entry)."""
    from .tables import _FORMAT, _read_table_text
    from .tables import fingerprint as fingerprint_of

    csv_path, json_path = folder / f"{fingerprint}.csv", folder / f"{fingerprint}.json"
    try:
        present = csv_path.is_file(), json_path.is_file()
    except OSError:
        return None
    if not any(present):
        return None
    if not all(present):
        return f"cached table {str(csv_path)!r} ignored: the {'JSON' if present[0] else 'CSV'} beside it is missing"
    try:
        meta = _read_json(json_path)
        recorded = meta.get("geometry_sha256")
        if meta.get("format") != _FORMAT:
            return f"cached table JSON {str(json_path)!r} ignored: its format is {meta.get('format')!r}, not {_FORMAT!r}"
        if recorded != fingerprint:
            return f"cached table JSON {str(json_path)!r} ignored: it records geometry sha256 {recorded!r}, not the plant's"
        if _csv_name(meta, json_path) != csv_path.name:
            return f"cached table JSON {str(json_path)!r} ignored: it names the CSV {meta.get('csv')!r}, not {csv_path.name!r}"
        params = meta.get("model_parameters")
        try:
            again = fingerprint_of(params, alpha_count=counts[0], beta_count=counts[1]) if isinstance(params, dict) else None
        except InputError:
            again = None
        if again != fingerprint:
            return f"cached table JSON {str(json_path)!r} ignored: its model_parameters do not give the geometry sha256 it records"
        text = _read_table_text(csv_path)
        sha = _sha256(text)
        if sha != meta.get("csv_sha256"):
            return (f"cached table {str(csv_path)!r} ignored: its SHA-256 {sha[:12]}… is not the "
                    f"{str(meta.get('csv_sha256'))[:12]}… its JSON records (truncated or changed)")
        table = _parsed(text, sha, str(csv_path))
    except DataFileError as exc:
        return f"cached table ignored: {exc}"
    if (table.alpha_deg.size, table.beta_deg.size) != counts:
        return (f"cached table {str(csv_path)!r} ignored: its grid has {table.alpha_deg.size} x {table.beta_deg.size} "
                f"nodes, expected {counts[0]} x {counts[1]}")
    return table, csv_path, sha


def aero_model(plant: Plant, *, cache: bool | None = None) -> tuple[AeroModel, AeroSource]:
    """The aerodynamic model a plant is analysed with, and where it came from.

    Parameters
    ----------
    plant : Plant
        The aircraft; only its ``[aero]`` values choose the table (its name,
        description, mass, rotors and uncertainty never do).
    cache : bool or None, optional
        Read and write the user cache (:func:`cache_folder`): True or False
        decides; None (default) follows ``ALLOC_NO_CACHE`` (:func:`cache_enabled`).

    Returns
    -------
    model : AeroModel
        :class:`~alloc.aircraft.trim.NoAero` for a plant without ``[aero]``,
        else an :class:`~alloc.aircraft.tables.AeroTable` of the plant's
        build-up on the 2.5° grid (``C_X .. C_n`` from α [rad], β [rad]).
    source : AeroSource
        Its kind (``"none"``, ``"committed table"``, ``"cached table"`` or
        ``"built table"``), CSV path, CSV SHA-256, the plant's fingerprint and
        a note on the cache.

    Raises
    ------
    InputError
        ``plant`` not a :class:`~alloc.aircraft.plant.Plant`, or ``cache``
        neither a bool nor None.
    DataFileError
        A committed table that is damaged (its JSON is not valid, or its CSV
        is not the one its JSON records).  A damaged cache entry, or a cache
        folder that cannot be read or written, is never an error.

    Examples
    --------
    >>> from alloc.aircraft.plant import load_plant
    >>> model, source = aero_model(load_plant("evtol8"))
    >>> source.kind, source.path.name
    ('committed table', 'evtol8.csv')
    >>> aero_model(load_plant("quad4"))[1].kind
    'none'
    """
    if not isinstance(plant, Plant):
        raise InputError(f"plant must be a Plant (see alloc.aircraft.load_plant); got {type(plant).__name__}")
    use_cache = cache_enabled(cache)
    if plant.aero is None:
        return NoAero(), AeroSource("none")
    from .aero import BuildUpModel
    from .tables import DEFAULT_STEP_DEG, AeroTable, _render, _write_texts, build_table
    from .tables import fingerprint as fingerprint_of

    parameters = BuildUpModel(plant).parameters
    n = round(90.0 / DEFAULT_STEP_DEG)
    counts = (4 * n + 1, 2 * n + 1)
    fp = fingerprint_of(parameters, alpha_count=counts[0], beta_count=counts[1])
    found = _committed(fp, plant.name)
    if found is not None:
        table, path, sha = found
        return table, AeroSource("committed table", path, sha, fp)
    note = None
    folder = cache_folder() if use_cache else None
    if folder is not None:
        hit = _cached(folder, fp, counts)
        if isinstance(hit, tuple):
            table, path, sha = hit
            return table, AeroSource("cached table", path, sha, fp)
        if isinstance(hit, str):
            note = hit + "; rebuilt"
    else:
        note = "cache disabled (cache=False)" if cache is False else f"cache disabled ({NO_CACHE_ENV} is set)"
    table = build_table(plant, step_deg=DEFAULT_STEP_DEG)
    if np.any((table.values == 0.0) & np.signbit(table.values)):
        # the CSV writes -0.0 as 0.0: so must the table, to be bit for bit the one read back from its file
        table = AeroTable(table.alpha_deg, table.beta_deg, table.values + 0.0)
    text, meta_text = _render(table, f"{fp}.csv", parameters, _CACHE_COMMAND)
    sha = _sha256(text)
    path = None
    if folder is not None:
        csv_path = folder / f"{fp}.csv"
        try:
            # made here, for good: AtomicWriter removes the folders it made for its probe, which
            # would pull the folder from under another process writing the same entry
            folder.mkdir(parents=True, exist_ok=True)
            _write_texts(((csv_path, text), (folder / f"{fp}.json", meta_text)))
        except OSError as exc:
            note = (note + "; " if note else "") + f"not cached: cache folder {str(folder)!r} cannot be created: {exc.strerror or exc}"
        except DataFileError as exc:
            note = (note + "; " if note else "") + f"not cached: {exc}"
        else:
            path = csv_path
    _PARSED[sha] = table
    while len(_PARSED) > _PARSED_MAX:
        _PARSED.popitem(last=False)
    return table, AeroSource("built table", path, sha, fp, note)

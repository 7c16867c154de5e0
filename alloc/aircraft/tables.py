"""Aerodynamic coefficient tables on a regular (α, β) grid, and their files.

A table holds ``C_X, C_Y, C_Z, C_l, C_m, C_n`` (the conventions of
:mod:`alloc.aircraft.aero`: body axes forward-right-down about the CG,
``F = q S_ref (C_X, C_Y, C_Z)``, ``M = q S_ref (s C_l, c̄ C_m, s C_n)``) at every
node of a regular grid: α from -180° to 180° and β from -90° to 90°, both
inclusive, in degrees.  Between nodes it is interpolated by a tensor-product
cubic spline, periodic in α (C² across α = ±180°) and not-a-knot in β.

Two physical constraints are enforced on every table: the rows α = -180° and
α = 180° are the same flow and must agree, and at β = ±90° (pure side flow) α
has no meaning, so the values there must not depend on α.  Both are checked to
``1e-9 (1 + max |value|)`` and then made exact (the 180° row is the -180° row,
and each β = ±90° column is its value at the middle α node), so the interpolant
is exactly periodic and exactly α-independent at β = ±90°.

Files: a CSV with the header ``alpha_deg,beta_deg,CX,CY,CZ,Cl,Cm,Cn`` and one
row per node (α outer, β inner), every float written with ``repr`` so reading
back is exact, and a JSON beside it naming the model, its parameters and the
command that made the table.  Writing the same table gives the same bytes.

The JSON also records ``geometry_sha256``, the fingerprint of everything that
determines the table's values (:func:`fingerprint`): the model's parameters
without the plant's name or any prose (:func:`~alloc.aircraft.aero.coefficient_parameters`:
reference lengths, constants, every component's geometry, model and version)
and the grid.  Two plants with the same fingerprint have the same table (on one
platform: the last bits of the build-up are the platform's libm), so
:func:`alloc.aircraft.aero_source.aero_model` picks a table by fingerprint,
never by name.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.interpolate import BSpline, NdBSpline, make_interp_spline

from .._validate import as_count
from ..errors import DataFileError, InputError
from ..runtime.files import AtomicWriter
from .aero import BuildUpModel, coefficient_parameters, validate_flow_angles
from .plant_model import Plant

__all__ = [
    "COEFFICIENTS",
    "COLUMNS",
    "DEFAULT_STEP_DEG",
    "FINGERPRINT_VERSION",
    "AeroTable",
    "build_table",
    "fingerprint",
    "fingerprint_inputs",
    "load_table",
    "plant_fingerprint",
    "write_table",
]

#: The coefficient names, in the order of the last axis of ``AeroTable.values``.
COEFFICIENTS = ("CX", "CY", "CZ", "Cl", "Cm", "Cn")
#: The CSV columns.
COLUMNS = ("alpha_deg", "beta_deg") + COEFFICIENTS
#: Grid step of :func:`build_table` [deg] (the committed tables use it).
DEFAULT_STEP_DEG = 2.5
#: Relative tolerance of the grid and constraint checks.
_TOL = 1e-9
#: Version of :func:`fingerprint`: change it when what enters the fingerprint changes, or when
#: :func:`build_table` gives other values for the same model parameters and grid (every table
#: recorded or cached under the old fingerprints is then no longer used).
FINGERPRINT_VERSION = 1
#: The format name in every table JSON.
_FORMAT = "alloc aerodynamic coefficient table"


def _regular(values: np.ndarray, start: float, stop: float, name: str) -> None:
    n = values.size
    if values.ndim != 1 or n < 5:
        raise InputError(f"{name} must be a 1-D grid of at least 5 nodes; got shape {values.shape}")
    expected = np.linspace(start, stop, n)
    step = (stop - start) / (n - 1)
    bad = np.flatnonzero(np.abs(values - expected) > _TOL * max(1.0, abs(step)))
    if bad.size:
        i = int(bad[0])
        raise InputError(
            f"{name} must be the regular grid from {start:g} to {stop:g} with {n} nodes (step {step:.12g}); "
            f"node {i} is {values[i]!r}, expected {expected[i]!r}"
        )


def _periodic_cubic(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Knots and coefficients of the periodic cubic interpolating spline along axis 0.

    The same spline as ``make_interp_spline(x, y, k=3, bc_type="periodic")``
    (``y[0] == y[-1]``), for equally spaced nodes: the collocation matrix is
    then circulant, so all trailing columns are solved at once by FFT (no
    per-column solve, no multi-threaded BLAS call).

    Parameters
    ----------
    x : ndarray, shape (n,)
        Equally spaced increasing nodes; the period is ``x[-1] - x[0]``.
    y : ndarray, shape (n, ...)

    Returns
    -------
    t : ndarray, shape (n + 6,)
    c : ndarray, shape (n + 2, ...)
    """
    k = 3
    period = x[-1] - x[0]
    t = np.concatenate([x[-k - 1 : -1] - period, x, x[1 : k + 1] + period])
    m = x.size - 1  # distinct nodes of one period
    design = BSpline.design_matrix(x[:-1], t, k).toarray()  # (m, m + k)
    matrix = design[:, :m].copy()
    matrix[:, :k] += design[:, m:]  # coefficients m..m+k-1 repeat 0..k-1
    column = matrix[:, 0]
    # circulant: matrix[i, j] = column[(i - j) mod m]; its eigenvalues fft(column) are >= 1/3
    rhs = y[:-1].reshape(m, -1)
    base = np.fft.ifft(np.fft.fft(rhs, axis=0) / np.fft.fft(column)[:, None], axis=0).real
    base = base.reshape((m,) + y.shape[1:])
    return t, np.concatenate([base, base[:k]])


@dataclass(frozen=True, eq=False)
class AeroTable:
    """Coefficient tables on a regular (α, β) grid [deg], with a smooth interpolant.

    Attributes
    ----------
    alpha_deg : ndarray, shape (na,)
        Regular grid from -180 to 180 inclusive [deg].
    beta_deg : ndarray, shape (nb,)
        Regular grid from -90 to 90 inclusive [deg].
    values : ndarray, shape (na, nb, 6)
        ``C_X, C_Y, C_Z, C_l, C_m, C_n`` at each node (read-only).  The row
        α = 180° equals the row α = -180°, and the columns β = ±90° do not
        depend on α (made exact on construction; see the module docstring).

    Raises
    ------
    InputError
        A grid that is not regular or does not span the ranges, values of the
        wrong shape or not finite, or values that violate periodicity in α or
        α-independence at β = ±90° by more than ``1e-9 (1 + max |value|)``.
    """

    alpha_deg: np.ndarray
    beta_deg: np.ndarray
    values: np.ndarray
    _spline: NdBSpline = field(init=False, repr=False)

    def __post_init__(self) -> None:
        alpha = np.array(self.alpha_deg, dtype=float)
        beta = np.array(self.beta_deg, dtype=float)
        values = np.array(self.values, dtype=float)
        _regular(alpha, -180.0, 180.0, "alpha_deg")
        _regular(beta, -90.0, 90.0, "beta_deg")
        alpha = np.linspace(-180.0, 180.0, alpha.size)
        beta = np.linspace(-90.0, 90.0, beta.size)
        if values.shape != (alpha.size, beta.size, 6):
            raise InputError(f"values must have shape (na, nb, 6) = {(alpha.size, beta.size, 6)}; got {values.shape}")
        if not np.all(np.isfinite(values)):
            raise InputError("values must be finite; the table holds NaN or infinity")
        tol = _TOL * (1.0 + float(np.max(np.abs(values))))
        gap = float(np.max(np.abs(values[-1] - values[0])))
        if gap > tol:
            raise InputError(f"values at alpha = -180 deg and 180 deg must agree (periodic in alpha); they differ by {gap:.3g}")
        values[-1] = values[0]
        middle = (alpha.size - 1) // 2
        for j, label in ((0, "-90"), (-1, "90")):
            spread = float(np.max(np.abs(values[:, j, :] - values[middle, j, :])))
            if spread > tol:
                raise InputError(
                    f"values at beta = {label} deg (pure side flow) must not depend on alpha; they vary by {spread:.3g}"
                )
            values[:, j, :] = values[middle, j, :]
        for arr in (alpha, beta, values):
            arr.flags.writeable = False
        object.__setattr__(self, "alpha_deg", alpha)
        object.__setattr__(self, "beta_deg", beta)
        object.__setattr__(self, "values", values)
        # tensor-product interpolation: not-a-knot cubic along β, then periodic cubic along α
        along_beta = make_interp_spline(beta, np.moveaxis(values, 1, 0), k=3)
        coef_b = np.moveaxis(along_beta.c, 0, 1)  # (na, nb_coef, 6)
        t_alpha, coef = _periodic_cubic(alpha, coef_b)
        spline = NdBSpline((t_alpha, along_beta.t), coef, 3, extrapolate=False)
        object.__setattr__(self, "_spline", spline)

    @property
    def step_deg(self) -> tuple[float, float]:
        """Grid steps (Δα, Δβ) [deg]."""
        return 360.0 / (self.alpha_deg.size - 1), 180.0 / (self.beta_deg.size - 1)

    def coefficients(self, alpha_rad: np.ndarray, beta_rad: np.ndarray) -> np.ndarray:
        """Interpolated coefficients.

        Parameters
        ----------
        alpha_rad : array_like, shape (n,) or scalar
            Angle of attack [rad]; any finite real, wrapped into [-π, π).
        beta_rad : array_like, shape (n,) or scalar
            Sideslip [rad] in [-π/2, π/2].  α and β broadcast against each other.

        Returns
        -------
        ndarray, shape (n, 6)
            ``C_X, C_Y, C_Z, C_l, C_m, C_n`` (body axes about the CG), from the
            tensor-product cubic spline: C² everywhere, periodic in α, and
            α-independent at β = ±90°.

        Raises
        ------
        InputError
            Non-finite angles (the message names ``alpha_rad`` or ``beta_rad``),
            β outside [-π/2, π/2], or lengths that differ.
        """
        alpha, beta = validate_flow_angles(alpha_rad, beta_rad)
        a = np.degrees(alpha)
        a = np.mod(a + 180.0, 360.0) - 180.0
        b = np.clip(np.degrees(beta), -90.0, 90.0)
        return self._spline(np.stack([a, b], axis=1))


def _steps_per_90(step_deg: float) -> int:
    """The number of grid steps in 90° for a step [deg]; InputError unless it divides 90 into at least 2."""
    if isinstance(step_deg, bool) or not isinstance(step_deg, (int, float)) or not math.isfinite(step_deg) or step_deg <= 0:
        raise InputError(f"step_deg must be a positive number of degrees; got {step_deg!r}")
    n = round(90.0 / step_deg)
    if n < 2 or abs(n * step_deg - 90.0) > 1e-9:
        raise InputError(f"step_deg must divide 90 into at least 2 steps (e.g. 1, 2.5, 5, 10); got {step_deg!r}")
    return n


def build_table(plant: Plant, *, step_deg: float = DEFAULT_STEP_DEG) -> AeroTable:
    """Tabulate the build-up model of a plant on a regular grid.

    Parameters
    ----------
    plant : Plant
        A plant without ``aero`` gives an all-zero table.
    step_deg : float, optional
        Grid step in α and β [deg]; must divide 90.  The default, 2.5° (145 × 73
        nodes), resolves the stall of the evtol8 wing: the interpolation error
        on off-grid points stays below 0.5 % of each coefficient's range
        (5° gives 6.6 % for C_X near the stall).

    Returns
    -------
    AeroTable
        Nodes α = -180..180, β = -90..90; the model's values (α = 180° set to
        α = -180°, β = ±90° set to their α = 0 values, both differing from the
        model by rounding only).

    Raises
    ------
    InputError
        A step that is not positive, finite and a divisor of 90.
    """
    n = _steps_per_90(step_deg)
    from ..runtime.memory import require_memory

    require_memory(f"step_deg {step_deg:g} ({(4 * n + 1) * (2 * n + 1):,} table cells)", (4 * n + 1) * (2 * n + 1), 4_000,
                   advice="use a coarser step (e.g. 1, 2.5 or 5 degrees)")
    alpha = np.linspace(-180.0, 180.0, 4 * n + 1)
    beta = np.linspace(-90.0, 90.0, 2 * n + 1)
    aa, bb = np.meshgrid(alpha, beta, indexing="ij")
    model = BuildUpModel(plant)
    values = model.coefficients(np.radians(aa.ravel()), np.radians(bb.ravel())).reshape(alpha.size, beta.size, 6)
    values[-1] = values[0]
    values[:, 0, :] = values[2 * n, 0, :]
    values[:, -1, :] = values[2 * n, -1, :]
    return AeroTable(alpha, beta, values)


def _grid_description(alpha_count: int, beta_count: int) -> dict:
    return {
        "alpha_deg": {"min": -180.0, "max": 180.0, "step": 360.0 / (alpha_count - 1), "count": int(alpha_count)},
        "beta_deg": {"min": -90.0, "max": 90.0, "step": 180.0 / (beta_count - 1), "count": int(beta_count)},
    }


def fingerprint_inputs(model_parameters: dict, *, alpha_count: int, beta_count: int) -> dict:
    """Everything that determines a table's values, as hashed by :func:`fingerprint`.

    Parameters
    ----------
    model_parameters : dict
        :attr:`~alloc.aircraft.aero.BuildUpModel.parameters` of the model tabulated.
    alpha_count, beta_count : int
        Grid nodes in α (-180..180°) and β (-90..90°), each at least 5; the
        steps are ``360 / (alpha_count - 1)`` and ``180 / (beta_count - 1)`` [deg].

    Returns
    -------
    dict
        ``fingerprint_version`` (:data:`FINGERPRINT_VERSION`), ``model_parameters``
        (:func:`~alloc.aircraft.aero.coefficient_parameters`: model, version,
        reference lengths, constants, components; not the plant's name, the
        description or the formulas as text) and ``grid`` (min, max, step and
        count of α and β).

    Raises
    ------
    InputError
        ``model_parameters`` not a dict, or counts that are not integers >= 5.
    """
    for name, count in (("alpha_count", alpha_count), ("beta_count", beta_count)):
        as_count(count, name, minimum=5, expected="an integer of at least 5 grid nodes")
    return {
        "fingerprint": "alloc aerodynamic table inputs",
        "fingerprint_version": FINGERPRINT_VERSION,
        "model_parameters": coefficient_parameters(model_parameters),
        "grid": _grid_description(int(alpha_count), int(beta_count)),
    }


def fingerprint(model_parameters: dict, *, alpha_count: int, beta_count: int) -> str:
    """SHA-256 of the canonical JSON of :func:`fingerprint_inputs`: the table's ``geometry_sha256``.

    Canonical JSON: keys sorted, no spaces, ASCII only, floats by ``repr``
    (``0.1`` is ``0.1``; ``-0.0`` stays distinct from ``0.0``), integers as
    integers.  It changes with every value the coefficients depend on and with
    the grid, and not with the plant's name, its description or anything
    outside ``[aero]`` (mass, rotors, uncertainty), which never enter a table.

    Parameters
    ----------
    model_parameters : dict
        :attr:`~alloc.aircraft.aero.BuildUpModel.parameters`.
    alpha_count, beta_count : int
        Grid nodes in α and β (145 and 73 for the 2.5° grid).

    Returns
    -------
    str
        64 lowercase hexadecimal digits.

    Raises
    ------
    InputError
        Parameters that are not JSON-serialisable (or hold NaN or infinity),
        or bad counts (:func:`fingerprint_inputs`).
    """
    inputs = fingerprint_inputs(model_parameters, alpha_count=alpha_count, beta_count=beta_count)
    try:
        text = json.dumps(inputs, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise InputError(f"model_parameters must be JSON-serialisable without NaN or infinity: {exc}") from None
    return hashlib.sha256(text.encode("ascii")).hexdigest()


def plant_fingerprint(plant: Plant, *, step_deg: float = DEFAULT_STEP_DEG) -> str:
    """The fingerprint (``geometry_sha256``) of the table :func:`build_table` makes for a plant.

    Computed from the plant alone (no table is built): the build-up model's
    parameters (:func:`fingerprint`) and the grid of ``step_deg``.

    Parameters
    ----------
    plant : Plant
        Only ``plant.aero`` enters (through :class:`~alloc.aircraft.aero.BuildUpModel`);
        the name, mass, rotors and uncertainty do not.
    step_deg : float, optional
        Grid step [deg], as for :func:`build_table` (default 2.5°).

    Returns
    -------
    str
        64 lowercase hexadecimal digits.

    Raises
    ------
    InputError
        A step that does not divide 90 (as :func:`build_table`).

    Examples
    --------
    >>> from alloc.aircraft.plant import load_plant
    >>> len(plant_fingerprint(load_plant("evtol8")))
    64
    """
    n = _steps_per_90(step_deg)
    return fingerprint(BuildUpModel(plant).parameters, alpha_count=4 * n + 1, beta_count=2 * n + 1)


def _number(x: float) -> str:
    return repr(float(x) + 0.0)  # + 0.0 turns -0.0 into 0.0


def _csv_text(table: AeroTable) -> str:
    lines = [",".join(COLUMNS)]
    for i, a in enumerate(table.alpha_deg):
        for j, b in enumerate(table.beta_deg):
            lines.append(",".join([_number(a), _number(b)] + [_number(c) for c in table.values[i, j]]))
    return "\n".join(lines) + "\n"


def write_table(
    table: AeroTable,
    csv_path: str | os.PathLike[str],
    json_path: str | os.PathLike[str],
    *,
    model_parameters: dict,
    command: str,
) -> None:
    """Write a table as CSV plus a JSON description; the same table gives the same bytes.

    Parameters
    ----------
    table : AeroTable
    csv_path : path-like
        Columns ``alpha_deg, beta_deg, CX, CY, CZ, Cl, Cm, Cn``, one row per
        node, α outer and β inner; floats by ``repr`` (exact round trip).
    json_path : path-like
        Names the model (``model_parameters["model"]``), its parameters, the
        command that regenerates the files, the grid, the conventions, the
        SHA-256 of the CSV text (``csv_sha256``) and the fingerprint of the
        table's inputs (``geometry_sha256``, :func:`fingerprint` of
        ``model_parameters`` and the grid).  No time stamps or absolute paths.
    model_parameters : dict
        JSON-serialisable parameters, e.g. :attr:`BuildUpModel.parameters`.
    command : str
        The command that regenerates the files (e.g. ``alloc aero build --plant evtol8 --out data/aero``).

    Raises
    ------
    InputError
        Parameters that are not JSON-serialisable (or hold NaN/infinity).
    DataFileError
        A file that cannot be written (no file is left half-written).
    """
    if not isinstance(table, AeroTable):
        raise InputError(f"table must be an AeroTable; got {type(table).__name__}")
    if not isinstance(model_parameters, dict):
        raise InputError(f"model_parameters must be a dict; got {type(model_parameters).__name__}")
    if not isinstance(command, str):
        raise InputError(f"command must be a string; got {type(command).__name__}")
    csv_path, json_path = Path(csv_path), Path(json_path)
    text, meta_text = _render(table, csv_path.name, model_parameters, command)
    _write_texts(((csv_path, text), (json_path, meta_text)))


def _render(table: AeroTable, csv_name: str, model_parameters: dict, command: str) -> tuple[str, str]:
    """The CSV text and the JSON text of a table (see :func:`write_table`)."""
    text = _csv_text(table)
    meta = {
        "format": _FORMAT,
        "version": 1,
        "model": model_parameters.get("model"),
        "command": command,
        "csv": csv_name,
        "csv_sha256": hashlib.sha256(text.encode("utf-8")).hexdigest(),
        "geometry_sha256": fingerprint(
            model_parameters, alpha_count=int(table.alpha_deg.size), beta_count=int(table.beta_deg.size)
        ),
        "columns": list(COLUMNS),
        "rows": "one per grid node, alpha outer, beta inner",
        "grid": _grid_description(int(table.alpha_deg.size), int(table.beta_deg.size)),
        "conventions": {
            "axes": "body axes forward-right-down, moments about the centre of gravity",
            "flow": "V_B = V (cos alpha cos beta, sin beta, sin alpha cos beta); alpha = atan2(w, u), beta = asin(v / V)",
            "normalisation": "F = q S_ref (CX, CY, CZ), M = q S_ref (s Cl, cbar Cm, s Cn), q = rho V^2 / 2",
            "interpolation": "tensor-product cubic spline: periodic in alpha, not-a-knot in beta",
        },
        "model_parameters": model_parameters,
    }
    try:
        meta_text = json.dumps(meta, indent=2, ensure_ascii=False, allow_nan=False) + "\n"
    except (TypeError, ValueError) as exc:
        raise InputError(f"model_parameters must be JSON-serialisable without NaN or infinity: {exc}") from None
    return text, meta_text


def _write_texts(files: tuple[tuple[Path, str], ...]) -> None:
    """Write text files atomically, as one set per folder (:class:`~alloc.runtime.files.AtomicWriter`).

    Raises
    ------
    DataFileError
        A folder that cannot be created or written, or a file that cannot be
        written; nothing is left half-written and no existing file is changed.
    """
    writers: dict[Path, AtomicWriter] = {}
    first = files[0][0]
    try:
        for path, content in files:
            writer = writers.get(path.parent) or writers.setdefault(path.parent, AtomicWriter(path.parent))
            writer.write_text(path.name, content)
        for writer in writers.values():
            writer.commit()
    except OSError as exc:
        for writer in writers.values():
            writer.abort()
        raise DataFileError(f"cannot write {str(exc.filename or first)!r}: {exc.strerror or exc}") from None
    except DataFileError:
        for writer in writers.values():
            writer.abort()
        raise


def load_table(csv_path: str | os.PathLike[str]) -> AeroTable:
    """Read a table written by :func:`write_table` (rows may come in any order).

    Parameters
    ----------
    csv_path : path-like

    Returns
    -------
    AeroTable

    Raises
    ------
    DataFileError
        A missing or unreadable file, a wrong header, a row with the wrong
        number of fields or a field that is not a finite number, a grid that is
        not regular or does not cover α = -180..180 and β = -90..90, a missing
        or duplicated node, or values that break periodicity in α or
        α-independence at β = ±90° (see :class:`AeroTable`).
    """
    return _parse_table(_read_table_text(csv_path), str(csv_path))


def _read_table_text(csv_path: str | os.PathLike[str]) -> str:
    """The text of a table file (universal newlines, so its SHA-256 is the one :func:`write_table` recorded)."""
    source = str(csv_path)
    try:
        return Path(csv_path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DataFileError(f"aero table {source!r} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFileError(f"aero table {source!r} cannot be read: {exc.__class__.__name__}") from None


def _parse_table(text: str, source: str) -> AeroTable:
    """The table in the text of a CSV file named ``source`` (for messages); see :func:`load_table`."""
    rows = list(csv.reader(io.StringIO(text)))
    if not rows or [h.strip() for h in rows[0]] != list(COLUMNS):
        found = rows[0] if rows else "an empty file"
        raise DataFileError(f"aero table {source!r}: the header must be {','.join(COLUMNS)}; got {found}")
    data = []
    for line_no, row in enumerate(rows[1:], start=2):
        if not row or all(not f.strip() for f in row):
            continue
        if len(row) != len(COLUMNS):
            raise DataFileError(f"aero table {source!r} line {line_no}: expected {len(COLUMNS)} fields; got {len(row)}")
        try:
            numbers = [float(f) for f in row]
        except ValueError:
            raise DataFileError(f"aero table {source!r} line {line_no}: fields must be numbers; got {row}") from None
        if not all(math.isfinite(x) for x in numbers):
            raise DataFileError(f"aero table {source!r} line {line_no}: fields must be finite; got {row}")
        data.append(numbers)
    if not data:
        raise DataFileError(f"aero table {source!r} has no data rows")
    arr = np.array(data)
    alpha_nodes = np.unique(arr[:, 0])
    beta_nodes = np.unique(arr[:, 1])
    try:
        _regular(alpha_nodes, -180.0, 180.0, "alpha_deg")
        _regular(beta_nodes, -90.0, 90.0, "beta_deg")
    except InputError as exc:
        raise DataFileError(f"aero table {source!r}: {exc}") from None
    na, nb = alpha_nodes.size, beta_nodes.size
    i = np.searchsorted(alpha_nodes, arr[:, 0])
    j = np.searchsorted(beta_nodes, arr[:, 1])
    flat = i * nb + j
    counts = np.bincount(flat, minlength=na * nb)
    if np.any(counts > 1):
        k = int(np.flatnonzero(counts > 1)[0])
        raise DataFileError(
            f"aero table {source!r}: node alpha = {alpha_nodes[k // nb]!r} deg, beta = {beta_nodes[k % nb]!r} deg "
            f"appears {int(counts[k])} times"
        )
    if np.any(counts == 0):
        k = int(np.flatnonzero(counts == 0)[0])
        raise DataFileError(
            f"aero table {source!r}: {int(np.sum(counts == 0))} of {na * nb} grid nodes are missing, "
            f"e.g. alpha = {alpha_nodes[k // nb]!r} deg, beta = {beta_nodes[k % nb]!r} deg"
        )
    values = np.empty((na * nb, 6))
    values[flat] = arr[:, 2:]
    try:
        return AeroTable(alpha_nodes, beta_nodes, values.reshape(na, nb, 6))
    except InputError as exc:
        raise DataFileError(f"aero table {source!r}: {exc}") from None

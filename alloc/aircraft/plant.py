"""Plant files: the aircraft as alloc reads it (TOML, SI units in key names, angles in degrees).

A plant file has the tables ``[environment]`` (``g_m_s2``, ``rho_kg_m3``),
``[mass]`` (``mass_kg``, ``inertia_kg_m2`` = {xx, yy, zz, xy, xz, yz}),
``[rotor_type]`` (``diameter_m``, ``thrust_coefficient``,
``torque_coefficient``, ``omega_min_rad_s``, ``omega_max_rad_s``), an array
``[[rotors]]`` (``name``, ``position_m``, ``thrust_axis``, ``tilt_axis``,
``tilt_deg``, ``spin``) and optionally ``[aero]`` with ``reference``, ``wing``,
``horizontal_tail``, ``vertical_tail``, ``fuselage`` and ``[[aero.booms]]``.
Body axes are forward-right-down about the centre of gravity.  Every key is
checked on load; an error names the key, what it found and what it expected.
A file is read into the dataclasses of :mod:`alloc.aircraft.plant_model`
(re-exported here) and written back by :func:`plant_file_text`.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from ..errors import DataFileError, InputError
from ..runtime.data import builtin_plants, plant_path
from .plant_model import Aero, Body, LiftingSurface, Plant, Rotor, RotorArrays, inertia_tensor

__all__ = [
    "Aero",
    "Body",
    "LiftingSurface",
    "Plant",
    "Rotor",
    "RotorArrays",
    "builtin_plants",
    "inertia_tensor",
    "load_plant",
    "plant_file_text",
    "plant_path",
]


# ----------------------------------------------------------------- reading
class _Reader:
    """Typed access to a TOML table, with errors that name the key."""

    def __init__(self, table: object, where: str, source: str) -> None:
        if not isinstance(table, dict):
            raise DataFileError(f"plant file {source!r}: {where} must be a table; got {type(table).__name__}")
        self.table = table
        self.where = where
        self.source = source
        self.used: set[str] = set()

    def _key(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where else key

    def error(self, key: str, message: str) -> DataFileError:
        return DataFileError(f"plant file {self.source!r}: {self._key(key)} {message}")

    def get(self, key: str, default: object = ...) -> object:
        self.used.add(key)
        if key not in self.table:
            if default is ...:
                raise self.error(key, "is missing")
            return default
        return self.table[key]

    def number(self, key: str, *, positive: bool = False, non_negative: bool = False, default: object = ...) -> float:
        value = self.get(key, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.error(key, f"must be a finite number; got {value!r}")
        if positive and not value > 0:
            raise self.error(key, f"must be positive; got {value!r}")
        if non_negative and value < 0:
            raise self.error(key, f"must not be negative; got {value!r}")
        return float(value)

    def vector(self, key: str, length: int = 3, *, unit: bool = False, default: object = ...) -> np.ndarray:
        value = self.get(key, default)
        if (
            not isinstance(value, list)
            or len(value) != length
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)
        ):
            raise self.error(key, f"must be a list of {length} finite numbers; got {value!r}")
        arr = np.array(value, dtype=float)
        if unit:
            # Scaled by the largest entry first, so that neither 1e308 nor 1e-310 entries
            # overflow or underflow the norm: the direction is all a unit vector keeps.
            largest = float(np.max(np.abs(arr)))
            if largest == 0.0:
                raise self.error(key, "must be a non-zero vector")
            arr = arr / largest
            arr = arr / np.linalg.norm(arr)
        return arr

    def sub(self, key: str, *, required: bool = True) -> _Reader | None:
        value = self.get(key, None if not required else ...)
        if value is None:
            return None
        return _Reader(value, self._key(key), self.source)

    def finish(self) -> None:
        unknown = sorted(set(self.table) - self.used)
        if unknown:
            raise self.error(unknown[0], f"is not a known key here (known: {', '.join(sorted(self.used))})")


def _surface(r: _Reader | None, *, chord_from_span: bool) -> LiftingSurface | None:
    if r is None:
        return None
    area = r.number("area_m2", positive=True)
    span = r.number("span_m", positive=True)
    chord = r.number("chord_m", positive=True, default=area / span if chord_from_span else ...)
    out = LiftingSurface(area, span, chord, r.vector("position_m"))
    r.finish()
    return out


def _body(r: _Reader | None) -> Body | None:
    if r is None:
        return None
    out = Body(r.number("length_m", positive=True), r.number("diameter_m", positive=True), r.vector("position_m"))
    r.finish()
    return out


def _aero(r: _Reader | None) -> Aero | None:
    if r is None:
        return None
    ref = r.sub("reference")
    area, span, chord = ref.number("area_m2", positive=True), ref.number("span_m", positive=True), ref.number("chord_m", positive=True)
    ref.finish()
    booms_raw = r.get("booms", [])
    if not isinstance(booms_raw, list):
        raise r.error("booms", f"must be an array of tables [[aero.booms]]; got {type(booms_raw).__name__}")
    booms = tuple(_body(_Reader(b, f"aero.booms[{i}]", r.source)) for i, b in enumerate(booms_raw))
    out = Aero(
        area,
        span,
        chord,
        _surface(r.sub("wing", required=False), chord_from_span=False),
        _surface(r.sub("horizontal_tail", required=False), chord_from_span=True),
        _surface(r.sub("vertical_tail", required=False), chord_from_span=True),
        _body(r.sub("fuselage", required=False)),
        booms,  # type: ignore[arg-type]
    )
    r.finish()
    return out


def load_plant(name_or_path: str | os.PathLike[str]) -> Plant:
    """Load and validate a plant file.

    Parameters
    ----------
    name_or_path : str or path-like
        A built-in plant name (``"evtol8"``, ``"quad4"``) or a path to a TOML file.

    Raises
    ------
    DataFileError
        A missing file, malformed TOML, or a missing, mistyped or
        out-of-range key (named in the message).
    """
    path = plant_path(name_or_path)
    source = str(path)
    from ..runtime.files import read_toml_with_sha256

    raw, sha256 = read_toml_with_sha256(path, "plant")
    top = _Reader(raw, "", source)
    name = top.get("name")
    if not isinstance(name, str) or not name:
        raise top.error("name", f"must be a non-empty string; got {name!r}")
    description = top.get("description", "")
    if not isinstance(description, str):
        raise top.error("description", f"must be a string; got {description!r}")

    env = top.sub("environment")
    g, rho = env.number("g_m_s2", positive=True), env.number("rho_kg_m3", positive=True)
    env.finish()

    mass = top.sub("mass")
    mass_kg = mass.number("mass_kg", positive=True)
    inertia_raw = mass.sub("inertia_kg_m2")
    moments = {k: inertia_raw.number(k, positive=True) for k in ("xx", "yy", "zz")}
    products = {k: inertia_raw.number(k, default=0.0) for k in ("xy", "xz", "yz")}
    inertia_raw.finish()
    mass.finish()
    inertia = inertia_tensor(**moments, **products)
    eig = np.linalg.eigvalsh(inertia)
    if not eig[0] > 0:
        raise mass.error("inertia_kg_m2", f"must be a positive-definite tensor; its smallest eigenvalue is {eig[0]:.6g}")
    # A rigid body's principal moments obey the triangle inequality (I1 + I2 >= I3: the mass lies in real space).
    if eig[0] + eig[1] < eig[2] * (1 - 1e-12):
        raise mass.error(
            "inertia_kg_m2",
            f"principal moments {eig[0]:.6g}, {eig[1]:.6g}, {eig[2]:.6g} kg m² violate the triangle inequality "
            f"({eig[0]:.6g} + {eig[1]:.6g} < {eig[2]:.6g}): no rigid body has this inertia",
        )

    rt = top.sub("rotor_type")
    diameter = rt.number("diameter_m", positive=True)
    c_t = rt.number("thrust_coefficient", positive=True)
    c_n = rt.number("torque_coefficient", non_negative=True)
    w_min = rt.number("omega_min_rad_s", non_negative=True)
    w_max = rt.number("omega_max_rad_s", positive=True)
    rt.finish()
    if w_min > w_max:
        raise rt.error("omega_min_rad_s", f"must not exceed omega_max_rad_s; got {w_min} > {w_max}")

    rotors_raw = top.get("rotors")
    if not isinstance(rotors_raw, list) or not rotors_raw:
        raise top.error("rotors", "must be a non-empty array of tables [[rotors]]")
    rotors = []
    for i, item in enumerate(rotors_raw):
        r = _Reader(item, f"rotors[{i}]", source)
        rname = r.get("name", f"R{i + 1}")
        if not isinstance(rname, str):
            raise r.error("name", f"must be a string; got {rname!r}")
        spin = r.get("spin")
        if type(spin) is not int or spin not in (1, -1):
            raise r.error("spin", f"must be +1 or -1; got {spin!r}")
        rotors.append(
            Rotor(
                rname,
                r.vector("position_m"),
                r.vector("thrust_axis", unit=True, default=[0.0, 0.0, -1.0]),
                r.vector("tilt_axis", unit=True, default=[1.0, 0.0, 0.0]),
                math.radians(r.number("tilt_deg", default=0.0)),
                int(spin),
            )
        )
        r.finish()
    names = [r.name for r in rotors]
    if len(set(names)) != len(names):
        raise top.error("rotors", f"names must be unique; got {names}")
    aero = _aero(top.sub("aero", required=False))
    uncertainty = _uncertainty(top.sub("uncertainty", required=False))
    top.finish()
    plant = Plant(
        name, mass_kg, g, rho, inertia, diameter, c_t, c_n, w_min, w_max, tuple(rotors), aero, source, uncertainty, sha256
    )
    _check_magnitudes(plant, top)
    return plant


#: The magnitudes alloc computes with: every derived rotor quantity (ω², thrust, reaction
#: torque, and each rotor's load factor and angular acceleration at full thrust) must lie
#: in this range, so that the products of up to three generators in a facet normal, and
#: their squares in its norm, stay inside double precision (1e±308).
MAGNITUDE_RANGE = (1e-50, 1e50)


def _power(x: float, n: int) -> float:
    """``x ** n`` with overflow as inf (a float power raises instead)."""
    try:
        return x**n
    except OverflowError:
        return math.inf


def _check_magnitudes(plant: Plant, top: _Reader) -> None:
    """Refuse a plant whose derived rotor quantities leave :data:`MAGNITUDE_RANGE`.

    A value that passes every per-key check can still overflow what is built
    from it (``omega_max_rad_s = 1e200`` gives ω² = inf) or underflow to zero
    (a 1e-100 m rotor has no thrust), which would silently remove a rotor's
    column of B.  The message names the quantity, the keys it is made of, its
    value and the range.
    """
    lo, hi = MAGNITUDE_RANGE
    rotor_keys = "rotor_type.diameter_m, rotor_type.thrust_coefficient, rotor_type.omega_max_rad_s, environment.rho_kg_m3"
    u_max = _power(plant.omega_max_rad_s, 2)
    thrust = plant.thrust_coefficient * plant.rho_kg_m3 * _power(plant.diameter_m, 4) * u_max / (4 * math.pi**2)
    torque = plant.torque_coefficient * plant.rho_kg_m3 * _power(plant.diameter_m, 5) * u_max / (4 * math.pi**2)
    weight = plant.mass_kg * plant.g_m_s2
    arm = max(float(np.max(np.abs(r.position_m))) for r in plant.rotors) * math.sqrt(3.0)
    inertia_min = float(np.linalg.eigvalsh(plant.inertia_kg_m2)[0])
    checks = [
        ("ω_max²", "rotor_type.omega_max_rad_s", u_max, "rad²/s²", plant.omega_max_rad_s > 0),
        ("the maximum rotor thrust", rotor_keys, thrust, "N", True),
        ("the maximum reaction torque", rotor_keys + ", rotor_type.torque_coefficient", torque, "N m", plant.torque_coefficient > 0),
        ("the weight m g", "mass.mass_kg, environment.g_m_s2", weight, "N", True),
        ("one rotor's load factor at full thrust", rotor_keys + ", mass.mass_kg", thrust / weight if weight else math.inf, "", True),
        (
            "one rotor's angular acceleration at full thrust",
            rotor_keys + ", rotors[].position_m, mass.inertia_kg_m2",
            (arm * thrust + torque) / inertia_min,
            "rad/s²",
            arm > 0 or plant.torque_coefficient > 0,
        ),
    ]
    for what, keys, value, unit, nonzero in checks:
        small = nonzero and abs(value) < lo
        if not math.isfinite(value) or abs(value) > hi or small:
            raise DataFileError(
                f"plant file {top.source!r}: {what} is {value:.6g}{' ' + unit if unit else ''}, outside the range "
                f"alloc computes in ({lo:g} to {hi:g} in magnitude); check {keys}"
            )


#: Uncertain parameters a plant file may declare, with the length of each (1: scalar).
UNCERTAIN_PARAMETERS = {
    "mass_kg": 1,
    "cg_offset_m": 3,
    "inertia_scale": 1,
    "thrust_coefficient": 1,
    "torque_coefficient": 1,
    "aero_scale": 1,
}


def _uncertainty(r: _Reader | None) -> dict[str, dict[str, object]]:
    """``[uncertainty]``: parameter = {distribution = "uniform", low, high} or {distribution = "normal", mean, std}."""
    if r is None:
        return {}
    out: dict[str, dict[str, object]] = {}
    for name in list(r.table):
        if name not in UNCERTAIN_PARAMETERS:
            raise r.error(name, f"is not an uncertain parameter alloc knows (known: {', '.join(UNCERTAIN_PARAMETERS)})")
        entry = r.sub(name)
        dist = entry.get("distribution")
        size = UNCERTAIN_PARAMETERS[name]
        def read(key: str, entry: _Reader = entry, size: int = size) -> np.ndarray:
            return np.atleast_1d(entry.number(key) if size == 1 else entry.vector(key, size))

        if dist == "uniform":
            low, high = read("low"), read("high")
            if np.any(low > high):
                raise entry.error("low", f"must not exceed high; got {low.tolist()} > {high.tolist()}")
            out[name] = {"distribution": "uniform", "low": low, "high": high}
        elif dist == "normal":
            mean, std = read("mean"), read("std")
            if np.any(std < 0):
                raise entry.error("std", f"must not be negative; got {std.tolist()}")
            out[name] = {"distribution": "normal", "mean": mean, "std": std}
        else:
            raise entry.error("distribution", f"must be 'uniform' or 'normal'; got {dist!r}")
        entry.finish()
    return out


def plant_file_text(plant: Plant, tilts_rad: object, *, name: str, comment: str) -> str:
    """The text of a plant file: the plant's own file with other rotor tilts and another name, nothing else changed.

    Every ``tilt_deg`` line of the ``[[rotors]]`` tables (in rotor order) is
    rewritten with the new angle in degrees (``repr``, so it reads back
    exactly); ``name`` is replaced; ``comment`` (lines, each prefixed with
    ``# ``) goes first.  The result is read back and checked: the same plant
    but for the name and the tilts.

    Parameters
    ----------
    plant : Plant
        Read from a file (``plant.source``).
    tilts_rad : array_like, shape (n_rotors,)
        The new tilts [rad].
    name : str
        The new plant's name.
    comment : str
        Where the design came from (one or more lines).

    Returns
    -------
    str

    Raises
    ------
    InputError
        A plant made in code (no file), tilts of the wrong length, or a
        source file without a top-level ``name`` or with another number of
        ``[[rotors]]`` tables (a table's own ``tilt_deg`` line, with its
        comment, is replaced by the new one right after the table's header).
    DataFileError
        The source file cannot be read.
    """
    import re
    import tomllib

    tilts = np.asarray(tilts_rad, dtype=float)
    if tilts.shape != (plant.n_rotors,) or not np.all(np.isfinite(tilts)):
        raise InputError(f"tilts_rad must be {plant.n_rotors} finite angles; got shape {tilts.shape}")
    if not plant.source:
        raise InputError(f"plant {plant.name!r} was made in code: there is no file to write a design from")
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_.+-]+", name):
        raise InputError(f"name must be letters, digits and _.+- ; got {name!r}")
    try:
        lines = Path(plant.source).read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise DataFileError(f"plant file {plant.source!r} cannot be read: {exc.strerror or exc}") from None
    out, rotor, in_rotor, named, top = [], -1, False, False, True
    for line in lines:
        if re.match(r"\s*\[", line):
            top = False
            in_rotor = line.split("#")[0].strip() == "[[rotors]]"
            rotor += in_rotor
            out.append(line)
            if in_rotor and rotor < plant.n_rotors:  # the new tilt first; the table's own tilt_deg line is dropped
                out.append(f"tilt_deg = {float(np.degrees(tilts[rotor]))!r}")
            continue
        if in_rotor and re.match(r"\s*tilt_deg\s*=", line):
            continue
        if top and not named and re.match(r"\s*name\s*=", line):
            line, named = 'name = "' + name + '"', True
        out.append(line)
    if rotor + 1 != plant.n_rotors or not named:
        raise InputError(f"plant file {plant.source!r}: expected a top-level name and {plant.n_rotors} [[rotors]] tables; "
                         f"found {rotor + 1} tables" + ("" if named else " and no name"))
    text = "\n".join(["# " + c for c in comment.splitlines()] + out) + "\n"
    raw = tomllib.loads(text)
    got = [math.radians(r["tilt_deg"]) for r in raw["rotors"]]
    # degrees by repr read back to within an ulp of the radians (the conversion rounds once each way)
    if raw["name"] != name or not np.allclose(got, tilts, rtol=4 * np.finfo(float).eps, atol=1e-300):
        raise InputError(f"plant file {plant.source!r}: the rewritten file does not read back with the new tilts")
    return text

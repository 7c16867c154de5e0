"""Requirements of a required-moment-set analysis (Söpper et al. 2021, results section), from TOML.

Degrees at the edges (the file, the command line), SI and radians inside.
The defaults are the paper's; it gives no q̇_max or ṙ_max, so alloc takes
q̇_max = 90 °/s² and ṙ_max = 30 °/s².
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path

from ..errors import DataFileError, InputError

__all__ = ["Requirements", "load_requirements", "requirements_for", "DEFAULT_N_BETA"]

#: Default direction counts per number of channels: the paper's (12, 12, 24) in 4-D,
#: (12, 24) in 3-D (β1 in [0, π], β2 in [0, 2π)), 24 in 2-D.
DEFAULT_N_BETA: dict[int, tuple[int, ...]] = {4: (12, 12, 24), 3: (12, 24), 2: (24,)}


@dataclass(frozen=True)
class Requirements:
    """Everything an RMS analysis needs besides the plant.

    Attributes
    ----------
    channels : tuple of str
        Channels of the analysis (default all four).
    envelope : str
        ``"cuboid"`` or ``"ellipsoid"``.
    velocity_limits_m_s : tuple of 3 floats
        ``|u|, |v|, |w|`` limits (or semi-axes) of the airspeed envelope [m/s].
    velocity_counts : tuple of 3 ints
        ``n_u, n_v, n_w``.
    phi_range_rad, theta_range_rad : (float, float)
        ``(Φ_min, Φ_max)``, ``(Θ_min, Θ_max)`` [rad].
    overshoot_phi_rad, overshoot_theta_rad : float
    n_phi, n_theta : int
    directions : str
        ``"grid"`` (the paper's n-spherical angles) or ``"uniform"``.
    n_beta : tuple of int or None
        Angle counts (k - 1 of them); None takes :data:`DEFAULT_N_BETA`.
    n_uniform : int
        Number of uniform directions.
    seed : int
        Seed of the uniform directions.
    scales : dict of str to float
        Channel scales of the query directions (n_z in 1, rates in rad/s²).
    maneuver : dict of str to float
        Maneuver limits (Δn_z in 1, rates in rad/s²).
    """

    channels: tuple[str, ...] = ("n_z", "p_dot", "q_dot", "r_dot")
    envelope: str = "cuboid"
    velocity_limits_m_s: tuple[float, float, float] = (8.0, 8.0, 3.0)
    velocity_counts: tuple[int, int, int] = (5, 5, 5)
    phi_range_rad: tuple[float, float] = (math.radians(-20.0), math.radians(20.0))
    theta_range_rad: tuple[float, float] = (math.radians(-20.0), math.radians(20.0))
    overshoot_phi_rad: float = math.radians(5.0)
    overshoot_theta_rad: float = math.radians(5.0)
    n_phi: int = 10
    n_theta: int = 10
    directions: str = "grid"
    n_beta: tuple[int, ...] | None = None
    n_uniform: int = 3456
    seed: int = 0
    scales: dict[str, float] = field(
        default_factory=lambda: {
            "n_z": 2.0,
            "p_dot": math.radians(1000.0),
            "q_dot": math.radians(1000.0),
            "r_dot": math.radians(120.0),
        }
    )
    maneuver: dict[str, float] = field(
        default_factory=lambda: {
            "n_z": 3.0 / 9.81,
            "p_dot": math.radians(90.0),
            "q_dot": math.radians(90.0),
            "r_dot": math.radians(30.0),
        }
    )

    def __post_init__(self) -> None:
        from ..aircraft.channels import check_channels

        object.__setattr__(self, "channels", check_channels(self.channels))
        if len(self.channels) < 2:
            raise InputError(f"an RMS analysis needs at least 2 channels; got {', '.join(self.channels)}")
        if self.envelope not in ("cuboid", "ellipsoid"):
            raise InputError(f"envelope must be 'cuboid' or 'ellipsoid'; got {self.envelope!r}")
        if self.directions not in ("grid", "uniform"):
            raise InputError(f"directions must be 'grid' or 'uniform'; got {self.directions!r}")
        for name in ("n_phi", "n_theta", "n_uniform"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise InputError(f"{name} must be a positive integer; got {value!r}")
        if any(v <= 0 for v in self.velocity_limits_m_s):
            raise InputError(f"velocity limits must be positive; got {self.velocity_limits_m_s}")
        for lo_hi, name in ((self.phi_range_rad, "phi"), (self.theta_range_rad, "theta")):
            if not lo_hi[0] <= lo_hi[1] or max(abs(lo_hi[0]), abs(lo_hi[1])) >= math.pi / 2:
                raise InputError(f"{name} range must be ordered and within ±90 deg; got {[math.degrees(x) for x in lo_hi]}")
        if self.n_beta is not None:
            want = len(self.channels) - 1
            if len(self.n_beta) != want or any(int(n) != n or n < 1 for n in self.n_beta):
                raise InputError(f"n_beta must be {want} positive integers for {len(self.channels)} channels; got {self.n_beta}")
        for table, name in ((self.scales, "scales"), (self.maneuver, "maneuver")):
            missing = [c for c in self.channels if c not in table]
            if missing:
                raise InputError(f"{name} lacks channel(s) {', '.join(missing)}")
            bad = [c for c in self.channels if not table[c] > 0]
            if bad:
                raise InputError(f"{name} must be positive; {bad[0]} is {table[bad[0]]}")
        from ..runtime.memory import require_memory

        n_dirs = self.n_directions
        require_memory(f"{n_dirs:,} query directions", n_dirs, 400, advice="ask for fewer directions (n_beta, n_uniform)")
        n_points = math.prod(self.velocity_counts) * self.n_phi * self.n_theta
        require_memory(f"{n_points:,} disturbance points (velocity counts x attitudes)", n_points, 2_000,
                       advice="ask for fewer velocity or attitude points")

    @property
    def beta_counts(self) -> tuple[int, ...]:
        """The angle counts in use (k - 1 numbers)."""
        return tuple(self.n_beta) if self.n_beta is not None else DEFAULT_N_BETA[len(self.channels)]

    @property
    def n_directions(self) -> int:
        """Number of query directions: ``n_uniform``, or the product of the grid's angle counts."""
        return self.n_uniform if self.directions == "uniform" else math.prod(self.beta_counts)

    def with_(self, **changes: object) -> "Requirements":
        """A copy with some fields changed (validated again).

        Parameters
        ----------
        **changes
            New values of fields, by field name (SI units and radians, as the
            attributes).

        Returns
        -------
        Requirements

        Raises
        ------
        InputError
            If the changed requirements do not validate.
        TypeError
            A name that is not a field.
        """
        return replace(self, **changes)  # type: ignore[arg-type]

    def to_dict(self) -> dict[str, object]:
        """The configuration in the units of a requirements file (degrees)."""
        rate = lambda c, v: v if c == "n_z" else math.degrees(v)  # noqa: E731
        return {
            "channels": list(self.channels),
            "envelope": {"shape": self.envelope, "limits_m_s": list(self.velocity_limits_m_s), "counts": list(self.velocity_counts)},
            "attitude": {
                "phi_deg": [math.degrees(x) for x in self.phi_range_rad],
                "theta_deg": [math.degrees(x) for x in self.theta_range_rad],
                "overshoot_phi_deg": math.degrees(self.overshoot_phi_rad),
                "overshoot_theta_deg": math.degrees(self.overshoot_theta_rad),
                "n_phi": self.n_phi,
                "n_theta": self.n_theta,
            },
            "directions": {"kind": self.directions, "n_beta": list(self.beta_counts), "n_uniform": self.n_uniform, "seed": self.seed},
            "scales": {c: rate(c, self.scales[c]) for c in self.channels},
            "maneuver": {c: rate(c, self.maneuver[c]) for c in self.channels},
            "units": "n_z in 1 (load factor), rates in deg/s^2",
        }


def load_requirements(path: str | os.PathLike[str]) -> Requirements:
    """Read a requirements TOML file (all tables optional; missing keys keep the paper's defaults).

    Layout::

        channels = ["n_z", "p_dot", "q_dot", "r_dot"]
        [envelope]   shape = "cuboid", limits_m_s = [8, 8, 3], counts = [5, 5, 5]
        [attitude]   phi_deg = [-20, 20], theta_deg = [-20, 20], overshoot_phi_deg = 5,
                     overshoot_theta_deg = 5, n_phi = 10, n_theta = 10
        [directions] kind = "grid", n_beta = [12, 12, 24], n_uniform = 3456, seed = 0
        [scales]     n_z = 2, p_dot = 1000, q_dot = 1000, r_dot = 120      # deg/s^2 for rates
        [maneuver]   n_z = 0.3058, p_dot = 90, q_dot = 90, r_dot = 30      # Δn_z in 1, deg/s^2

    Parameters
    ----------
    path : str or path-like
        The TOML file.

    Returns
    -------
    Requirements
        Angles and rates converted to radians.

    Raises
    ------
    DataFileError
        An unreadable file, an unknown key or a value of the wrong type.
    InputError
        Values that do not validate (the message names the file).
    """
    from ..runtime.files import read_toml

    path = Path(path)
    raw = read_toml(path, "requirements")
    known = {"channels", "envelope", "attitude", "directions", "scales", "maneuver", "description"}
    unknown = sorted(set(raw) - known)
    if unknown:
        raise DataFileError(f"requirements file {str(path)!r}: {unknown[0]} is not a known key (known: {', '.join(sorted(known))})")
    base = Requirements()
    changes: dict[str, object] = {}

    def table(name: str, keys: set[str]) -> dict:
        t = raw.get(name, {})
        if not isinstance(t, dict):
            raise DataFileError(f"requirements file {str(path)!r}: {name} must be a table")
        bad = sorted(set(t) - keys)
        if bad:
            raise DataFileError(f"requirements file {str(path)!r}: {name}.{bad[0]} is not a known key (known: {', '.join(sorted(keys))})")
        return t

    try:
        if "channels" in raw:
            changes["channels"] = tuple(raw["channels"])
        env = table("envelope", {"shape", "limits_m_s", "counts"})
        if "shape" in env:
            changes["envelope"] = env["shape"]
        if "limits_m_s" in env:
            changes["velocity_limits_m_s"] = tuple(float(x) for x in env["limits_m_s"])
        if "counts" in env:
            changes["velocity_counts"] = tuple(int(x) for x in env["counts"])
        att = table("attitude", {"phi_deg", "theta_deg", "overshoot_phi_deg", "overshoot_theta_deg", "n_phi", "n_theta"})
        if "phi_deg" in att:
            changes["phi_range_rad"] = tuple(math.radians(float(x)) for x in att["phi_deg"])
        if "theta_deg" in att:
            changes["theta_range_rad"] = tuple(math.radians(float(x)) for x in att["theta_deg"])
        for key, target in (("overshoot_phi_deg", "overshoot_phi_rad"), ("overshoot_theta_deg", "overshoot_theta_rad")):
            if key in att:
                changes[target] = math.radians(float(att[key]))
        for key in ("n_phi", "n_theta"):
            if key in att:
                changes[key] = att[key]
        dirs = table("directions", {"kind", "n_beta", "n_uniform", "seed"})
        if "kind" in dirs:
            changes["directions"] = dirs["kind"]
        if "n_beta" in dirs:
            changes["n_beta"] = tuple(int(x) for x in dirs["n_beta"])
        for key in ("n_uniform", "seed"):
            if key in dirs:
                changes[key] = dirs[key]
        for name, target in (("scales", "scales"), ("maneuver", "maneuver")):
            t = table(name, {"n_z", "p_dot", "q_dot", "r_dot"})
            merged = dict(getattr(base, target))
            for c, v in t.items():
                merged[c] = float(v) if c == "n_z" else math.radians(float(v))
            changes[target] = merged
        return replace(base, **changes)  # type: ignore[arg-type]
    except DataFileError:
        raise
    except (TypeError, ValueError) as exc:
        if isinstance(exc, InputError):
            raise InputError(f"requirements file {str(path)!r}: {exc}") from None
        raise DataFileError(f"requirements file {str(path)!r}: a value has the wrong type ({exc})") from None


def requirements_for(
    path: str | os.PathLike[str] | None = None,
    *,
    channels: tuple[str, ...] | list[str] | None = None,
    n_beta: tuple[int, ...] | list[int] | None = None,
    n_attitude: tuple[int, int] | list[int] | None = None,
    directions: str | None = None,
    n_uniform: int | None = None,
) -> Requirements:
    """The requirements of one analysis: a file (or the paper's defaults) with options laid over it.

    Every command and the design study build their requirements here.

    Parameters
    ----------
    path : path-like, optional
        A requirements TOML file (:func:`load_requirements`); default the paper's.
    channels : sequence of str, optional
        Replaces the channels; the file's ``n_beta`` is dropped (the default
        for the new dimension is taken) when it has the wrong length for them.
    n_beta : sequence of int, optional
        Direction angle counts (k - 1 numbers).
    n_attitude : (int, int), optional
        ``(n_phi, n_theta)``.
    directions : str, optional
        ``"grid"`` or ``"uniform"``.
    n_uniform : int, optional
        Number of uniform directions.

    Returns
    -------
    Requirements
    """
    req = Requirements() if path is None else load_requirements(path)
    changes: dict[str, object] = {}
    if channels is not None:
        changes["channels"] = tuple(channels)
        if n_beta is None and req.n_beta is not None and len(req.n_beta) != len(channels) - 1:
            changes["n_beta"] = None  # the file's counts are for another dimension: take the default
    if n_beta is not None:
        changes["n_beta"] = tuple(n_beta)
    if n_attitude is not None:
        changes["n_phi"], changes["n_theta"] = n_attitude
    if directions is not None:
        changes["directions"] = directions
    if n_uniform is not None:
        changes["n_uniform"] = n_uniform
    return req.with_(**changes) if changes else req

"""Required moment sets and controllability margins (Söpper, Zhang, Bähr, Holzapfel 2021, sections 2.1-2.5).

Pipeline, all in the generalized-force channels (Δn_z = n_z - 1 and angular
accelerations in rad/s²; deviations from hover):

1. trim at every boundary point of the airspeed envelope (eq. 10);
2. attitude deviations around each trim (eq. 11-14), air velocity fixed;
3. disturbance accelerations (eq. 15-19): required moments = -aerodynamic
   moments, required thrust from eq. 17, ``I^-1 (L, M, N)``, ``n_z = T/(m g)``;
4. the disturbance set: convex hull of those points and the hover point;
5. query directions (eq. 20-24, or uniform on the scaled sphere);
6. ``a_RMS,D`` (hull), ``a_RMS,M`` (eq. 29), ``a_RMS`` (eq. 30), ``a_AMS``
   (the rotors' AMS from hover), margins (eq. 32), criterion (eq. 31).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .._ties import tolerant_smallest
from ..aircraft.channels import hover_point, to_channels
from ..aircraft.envelope import cuboid_boundary_points, ellipsoid_boundary_points
from ..aircraft.frames import body_from_control
from ..aircraft.plant import Plant
from ..aircraft.rotors import hover_ams
from ..aircraft.trim import (
    AeroModel,
    TrimResult,
    aero_forces_moments,
    default_aero_model,
    trim,
)
from ..errors import InputError
from ..geometry.ams import AttainableMomentSet
from ..geometry.hull import PointHull
from ..rays import boundary_scale
from ..runtime.executor import MapLike, run_map
from .containment import (
    ContainmentResult,
    WorstDirection,
    _finite_or_none,
    exact_containment,
    worst_margin_direction,
)
from .margins import GridMetrics, MarginStats, margins
from .requirements import Requirements

__all__ = [
    "attitude_bounds",
    "disturbance_points",
    "spherical_directions",
    "uniform_scaled_directions",
    "query_directions",
    "maneuver_scale",
    "RMSResult",
    "analyse",
    "direction_study",
    "attitude_study",
    "plane_sections",
]

def attitude_bounds(trim_angle: np.ndarray, limits: tuple[float, float], overshoot: float) -> tuple[np.ndarray, np.ndarray]:
    """Equations 11-14: ``[min(lo, trim - overshoot), max(hi, trim + overshoot)]`` per trim point [rad].

    Parameters
    ----------
    trim_angle : array_like, shape (n,)
        Trim roll or pitch angle of each point [rad].
    limits : tuple of float
        ``(lo, hi)``: the required attitude range [rad].
    overshoot : float
        Deviation required around every trim angle [rad].

    Returns
    -------
    lower, upper : ndarray, shape (n,)
        Attitude bounds per trim point [rad].
    """
    trim_angle = np.asarray(trim_angle, float)
    return np.minimum(limits[0], trim_angle - overshoot), np.maximum(limits[1], trim_angle + overshoot)


def _channel_values(plant: Plant, force: np.ndarray, moment: np.ndarray, phi: np.ndarray, theta: np.ndarray, channels: Sequence[str]) -> np.ndarray:
    """Disturbance accelerations (eq. 15-19) of aerodynamic forces/moments at attitudes, as deviations from hover."""
    X, Y, Z = force[:, 0], force[:, 1], force[:, 2]
    thrust = Z - np.tan(theta) / np.cos(phi) * X + np.tan(phi) * Y + plant.weight_n / (np.cos(theta) * np.cos(phi))  # eq. 17
    # eq. 15, 18 and 19: required moments are the negative aerodynamic ones; deviations from hover
    return to_channels(plant, thrust, -moment, channels) - hover_point(channels)


@dataclass(frozen=True)
class DisturbanceSet:
    """The disturbance points and their hull.

    Attributes
    ----------
    points : ndarray, shape (p, k)
        Trim points, attitude-deviation points and the hover point (0), in the
        channels, as deviations from hover.
    trim : TrimResult
        Trim at every envelope boundary point (failed ones are excluded from the
        points and listed by their status).  Trims whose thrust exceeds the
        rotor limits (status ``"exceeds_limits"``) stay in: the disturbance at
        that airspeed exists whether or not the rotors can hold it, and the
        AMS comparison is what judges the rotors.
    hull : PointHull
    seconds : dict of str to float
    v_control : ndarray, shape (p, 3)
        Airspeed in the control frame [m/s] each point was computed at (0 for hover).
    phi_rad, theta_rad : ndarray, shape (p,)
        Roll and pitch attitude of each point [rad] (0 for hover).
    kind : ndarray of str, shape (p,)
        ``"hover"`` (the zero-disturbance point), ``"trim"`` (the trim attitude
        at an envelope point) or ``"attitude"`` (an attitude deviation, eq. 11-14).
    """

    points: np.ndarray
    trim: TrimResult
    hull: PointHull
    seconds: dict[str, float]
    v_control: np.ndarray | None = None
    phi_rad: np.ndarray | None = None
    theta_rad: np.ndarray | None = None
    kind: np.ndarray | None = None

    def describe(self, index: int) -> dict[str, object]:
        """Where disturbance point ``index`` came from: its kind, airspeed [m/s], attitude [deg] and value (SI)."""
        i = int(index)
        if not 0 <= i < self.points.shape[0]:
            raise InputError(f"index must be in [0, {self.points.shape[0]}); got {index!r}")
        out: dict[str, object] = {"index": i, "point": self.points[i].tolist()}
        if self.kind is not None:
            out |= {"kind": str(self.kind[i]), "v_control_m_s": self.v_control[i].tolist(),
                    "phi_deg": math.degrees(float(self.phi_rad[i])), "theta_deg": math.degrees(float(self.theta_rad[i]))}
        return out


def disturbance_points(plant: Plant, req: Requirements, *, aero: AeroModel | None = None) -> DisturbanceSet:
    """Steps 1-4: trim the envelope, deviate the attitudes, collect the disturbance accelerations, hull them.

    Parameters
    ----------
    plant : Plant
        Mass, inertia and aerodynamics of the aircraft.
    req : Requirements
        Airspeed envelope, attitude ranges and grid, and the channels.
    aero : AeroModel, optional
        Default: the plant's committed table or build-up model
        (:func:`~alloc.aircraft.trim.default_aero_model`).

    Returns
    -------
    DisturbanceSet
        The points (deviations from hover, shape (p, k), in channel units), the
        trim of every envelope point, their hull with its origin at hover, and
        wall times [s].
    """
    clock = time.perf_counter
    model = default_aero_model(plant) if aero is None else aero
    t0 = clock()
    lim = np.array(req.velocity_limits_m_s)
    if req.envelope == "cuboid":
        v = cuboid_boundary_points(-lim, lim, req.velocity_counts)
    else:
        v = ellipsoid_boundary_points(lim, req.velocity_counts)
    tr = trim(plant, v, aero=model)
    t1 = clock()
    ok = np.flatnonzero(tr.converged)
    phi_lo, phi_hi = attitude_bounds(tr.phi[ok], req.phi_range_rad, req.overshoot_phi_rad)
    th_lo, th_hi = attitude_bounds(tr.theta[ok], req.theta_range_rad, req.overshoot_theta_rad)
    s_phi = np.linspace(0.0, 1.0, req.n_phi)
    s_th = np.linspace(0.0, 1.0, req.n_theta)
    phi = phi_lo[:, None, None] + (phi_hi - phi_lo)[:, None, None] * s_phi[None, :, None]
    theta = th_lo[:, None, None] + (th_hi - th_lo)[:, None, None] * s_th[None, None, :]
    phi, theta = np.broadcast_arrays(phi, theta)
    n_att = req.n_phi * req.n_theta
    phi = np.concatenate([tr.phi[ok], phi.reshape(-1)])  # the trim points themselves first
    theta = np.concatenate([tr.theta[ok], theta.reshape(-1)])
    v_c = np.concatenate([v[ok], np.repeat(v[ok], n_att, axis=0)])
    v_b = np.einsum("nij,nj->ni", body_from_control(phi, theta), v_c)
    force, moment = aero_forces_moments(plant, model, v_b)
    pts = _channel_values(plant, force, moment, phi, theta, req.channels)
    pts = np.vstack([np.zeros((1, len(req.channels))), pts])  # the zero-disturbance hover point
    t2 = clock()
    hull = PointHull(pts, np.zeros(len(req.channels)))
    t3 = clock()
    kind = np.array(["hover"] + ["trim"] * ok.size + ["attitude"] * (ok.size * n_att))
    return DisturbanceSet(pts, tr, hull, {"trim": t1 - t0, "disturbance_points": t2 - t1, "hull": t3 - t2},
                          np.vstack([np.zeros((1, 3)), v_c]), np.concatenate([[0.0], phi]), np.concatenate([[0.0], theta]), kind)


def spherical_directions(scales: Sequence[float], counts: Sequence[int]) -> np.ndarray:
    """Query directions from n-spherical angles (eq. 20-24), linearly spaced.

    For k channels, k - 1 angles: β_1 .. β_{k-2} in [0, π] (end points
    included) and β_{k-1} in [0, 2π) (end point excluded), with the given
    counts.  ``d_1 = s_1 cos β_1``, ``d_i = s_i sin β_1 ... sin β_{i-1} cos β_i``,
    ``d_k = s_k sin β_1 ... sin β_{k-1}``, then normalised.  The poles repeat
    (as in the paper, which counts ``n_β = Π counts`` directions).

    Parameters
    ----------
    scales : sequence of float
        Scale ``s_i`` of each of the k channels (n_z in 1, rates in rad/s²), positive.
    counts : sequence of int
        Number of values of each angle β_1 .. β_{k-1}, k - 1 entries.

    Returns
    -------
    ndarray, shape (Π counts, k)
        Unit directions in the channels' units.
    """
    s = np.asarray(scales, float)
    k = s.size
    if len(counts) != k - 1:
        raise InputError(f"counts must have {k - 1} entries for {k} channels; got {list(counts)}")
    axes = [np.linspace(0.0, np.pi, int(c)) for c in counts[:-1]]
    axes.append(np.linspace(0.0, 2.0 * np.pi, int(counts[-1]), endpoint=False))
    grids = np.meshgrid(*axes, indexing="ij")
    beta = [g.ravel() for g in grids]
    d = np.empty((beta[0].size, k))
    sin_prod = np.ones(beta[0].size)
    for i in range(k - 1):
        d[:, i] = s[i] * sin_prod * np.cos(beta[i])
        sin_prod = sin_prod * np.sin(beta[i])
    d[:, k - 1] = s[k - 1] * sin_prod
    return d / np.linalg.norm(d, axis=1)[:, None]


def uniform_scaled_directions(scales: Sequence[float], n: int, seed: int) -> np.ndarray:
    """Directions uniform on the unit sphere of the scaled coordinates, mapped back and normalised.

    Parameters
    ----------
    scales : sequence of float
        Scale of each of the k channels (n_z in 1, rates in rad/s²), positive.
    n : int
        Number of directions.
    seed : int
        Seed of the draw (:func:`~alloc.geometry.directions.uniform_directions`);
        the same seed gives the same directions.

    Returns
    -------
    ndarray, shape (n, k)
        Unit directions in the channels' units.
    """
    from ..geometry.directions import uniform_directions

    s = np.asarray(scales, float)
    d = uniform_directions(n, s.size, seed=seed) * s
    return d / np.linalg.norm(d, axis=1)[:, None]


def query_directions(req: Requirements) -> np.ndarray:
    """The requirement's query directions (grid or uniform), shape (n, k), unit length."""
    scales = [req.scales[c] for c in req.channels]
    if req.directions == "grid":
        return spherical_directions(scales, req.beta_counts)
    return uniform_scaled_directions(scales, req.n_uniform, req.seed)


def maneuver_scale(directions: np.ndarray, limits: Sequence[float]) -> np.ndarray:
    """Equation 29: ``a_RMS,M = 1 / max(|d ⊘ limits|)``, the ray scale of the maneuver cuboid.

    Parameters
    ----------
    directions : ndarray, shape (n, k)
        Query directions, one per row (channel units).
    limits : sequence of float
        Maneuver limit of each channel (Δn_z in 1, rates in rad/s²), positive.

    Returns
    -------
    ndarray, shape (n,)
        λ with ``λ d`` on the boundary of the box ``|x_i| <= limits_i``.
    """
    return 1.0 / np.max(np.abs(directions / np.asarray(limits, float)), axis=1)


@dataclass(frozen=True)
class RMSResult(GridMetrics):
    """Required and attainable accelerations along every query direction.

    Attributes
    ----------
    channels : tuple of str
    directions : ndarray, shape (n, k)
        Unit query directions (channel units: n_z in 1, rates in rad/s²).
    direction_kind : str
        ``"grid"`` or ``"uniform"``.
    a_disturbance, a_maneuver, a_required, a_attainable : ndarray, shape (n,)
        ``a_RMS,D``, ``a_RMS,M``, ``a_RMS = a_RMS,D + a_RMS,M``, ``a_AMS``.
    margin : ndarray, shape (n,)
        Equation 32.
    disturbance : DisturbanceSet
    ams : AttainableMomentSet
    requirements : Requirements
    seconds : dict of str to float
    plant_name : str
    """

    channels: tuple[str, ...]
    directions: np.ndarray
    direction_kind: str
    a_disturbance: np.ndarray
    a_maneuver: np.ndarray
    a_required: np.ndarray
    a_attainable: np.ndarray
    margin: np.ndarray
    disturbance: DisturbanceSet
    ams: AttainableMomentSet
    requirements: Requirements
    seconds: dict[str, float] = field(default_factory=dict)
    plant_name: str = ""

    @property
    def n_directions(self) -> int:
        return int(self.directions.shape[0])

    @property
    def stats(self) -> MarginStats:
        """The paper's grid metrics of equation 32 over the query directions (sampled)."""
        return MarginStats.of(self.margin)

    @property
    def grid_controllable(self) -> bool:
        """Equation 31 on the query directions (the paper's verdict, sampled): ``min(a_AMS - a_RMS) >= 0``.

        Only as good as the grid: a thin failing band between grid directions
        is not seen.  :attr:`controllable` is the exact verdict.
        """
        return bool(np.min(self.a_attainable - self.a_required) >= 0)

    @cached_property
    def exact(self) -> ContainmentResult:
        """Exact containment of the disturbance hull D and of D ⊕ M (maneuver box) in the AMS, by support functions."""
        return exact_containment(self.ams, self.disturbance.points, [self.requirements.maneuver[c] for c in self.channels])

    @property
    def controllable(self) -> bool:
        """The exact verdict: every disturbance combined with every maneuver is attainable, ``required_scale >= 1``.

        Independent of any direction grid; it implies :attr:`grid_controllable`
        for every grid.
        """
        return self.exact.controllable

    @cached_property
    def worst_direction(self) -> WorstDirection:
        """The searched direction of smallest eq.-32 margin (does not depend on the query grid).

        Started from uniform directions, the query directions and the
        directions of the disturbance points, then refined locally
        (:func:`alloc.controllability.containment.worst_margin_direction`).
        """
        req = self.requirements
        starts = np.vstack([self.directions, self.disturbance.points[1:]])
        starts = starts[np.linalg.norm(starts, axis=1) > 0]
        return worst_margin_direction(self.ams, self.disturbance.hull, [req.maneuver[c] for c in self.channels],
                                      [req.scales[c] for c in self.channels], start_directions=starts)

    def exact_dict(self) -> dict[str, object]:
        """JSON-ready exact containment, each binding case traced to its airspeed and attitude."""
        ex = self.exact
        out: dict[str, object] = {"controllable": ex.controllable, "disturbance_points_outside": ex.disturbance_points_outside,
                                  "n_disturbance_points": ex.n_points,
                                  "disturbance_scale": _finite_or_none(ex.disturbance_scale),
                                  "required_scale": _finite_or_none(ex.required_scale)}
        for key, binding in (("binding", ex.required_binding), ("disturbance_binding", ex.disturbance_binding)):
            out[key] = None if binding is None else binding.to_dict() | {"source": self.disturbance.describe(binding.point_index)}
        out["worst_point"] = self.disturbance.describe(ex.worst_point_index) | {"violation": ex.worst_point_violation,
                                                                                 "scale": _finite_or_none(ex.worst_point_scale)}
        out["outside_indices"] = [int(i) for i in ex.outside_indices]
        out["definition"] = ("disturbance_scale: largest s with s*D inside the AMS; required_scale: largest s with s*(D + M) "
                             "inside (every disturbance with every maneuver, Minkowski sum); controllable: required_scale >= 1")
        return out

    def worst(self, count: int = 10) -> list[dict[str, object]]:
        """The ``count`` directions with the smallest margin, each with its parts."""
        order = tolerant_smallest(self.margin, count)
        return [
            {
                "index": int(i),
                "direction": dict(zip(self.channels, self.directions[i].tolist())),
                "a_disturbance": float(self.a_disturbance[i]),
                "a_maneuver": float(self.a_maneuver[i]),
                "a_required": float(self.a_required[i]),
                "a_attainable": float(self.a_attainable[i]),
                "margin": float(self.margin[i]),
            }
            for i in order
        ]


    def failed_trims(self) -> list[dict[str, object]]:
        """The envelope points whose trim did not converge (excluded from the disturbance points)."""
        tr = self.disturbance.trim
        return [
            {"v_control": tr.v_control[i].tolist(), "status": str(tr.status[i]), "residual_N": float(tr.residual[i])}
            for i in np.flatnonzero(~tr.converged)
        ]

    def limit_exceeding_trims(self) -> list[dict[str, object]]:
        """The envelope points whose trim needs a thrust outside the rotors' zero-moment range.

        Status ``"exceeds_limits"`` (:func:`~alloc.aircraft.trim.trim`): the
        force balance is solved, but the thrust it needs lies outside
        ``[T_min, T_max]``, what the rotors give with zero net moment.  These
        points stay in the disturbance set (the disturbance exists whether
        or not the rotors can hold it); this list only says which they are.

        Returns
        -------
        list of dict
            One per such point, in envelope order: ``v_control`` [m/s],
            ``status``, ``thrust_N``, ``n_z`` (required, T/(m g)), ``limit``
            (``"n_z_max"`` or ``"n_z_min"``) and ``ratio`` (required over
            available; None when nothing is available).
        """
        tr = self.disturbance.trim
        n_z = tr.n_z
        return [
            {"v_control": tr.v_control[i].tolist(), "status": str(tr.status[i]), "thrust_N": float(tr.thrust[i]),
             "n_z": _finite_or_none(float(n_z[i])), "limit": str(tr.limit[i]), "ratio": _finite_or_none(float(tr.limit_ratio[i]))}
            for i in np.flatnonzero(tr.exceeds_limits)
        ]

    def trim_limits_dict(self) -> dict[str, object]:
        """JSON-ready rotor limits of the trim: the zero-moment thrust [N] and load-factor range and what they mean."""
        tr = self.disturbance.trim
        return {"thrust_N": [_finite_or_none(float(x)) for x in tr.thrust_range],
                "n_z": [_finite_or_none(x) for x in tr.n_z_range],
                "definition": ("a trim exceeds the limits when the thrust T its force balance (eq. 10) needs lies outside "
                               "[T_min, T_max], the least and most total thrust of rotor inputs omega^2 in "
                               "[omega_min^2, omega_max^2] with zero net moment (the AMS's n_z axis through hover); "
                               "ratio = T / T_max (T / T_min below the range). Such points stay in the disturbance set: "
                               "the disturbance exists whether or not the rotors can hold it")}

    def to_dict(self) -> dict[str, object]:
        """JSON-ready summary (``rms.json``): settings, grid metrics, verdict, worst directions; SI units.

        Beside ``failed_trims`` (left out of the disturbance set):
        ``n_trims_exceeding_limits`` and ``trims_exceeding_limits``
        (:meth:`limit_exceeding_trims`, kept in the set) and ``trim_limits``
        (:meth:`trim_limits_dict`, with its definition).
        """
        tr = self.disturbance.trim
        return {
            "plant": self.plant_name,
            "requirements": self.requirements.to_dict(),
            "channels": list(self.channels),
            "direction_kind": self.direction_kind,
            "n_directions": self.n_directions,
            "n_disturbance_points": int(self.disturbance.points.shape[0]),
            "n_trim_points": int(tr.status.size),
            "failed_trims": self.failed_trims(),
            "n_trims_exceeding_limits": int(np.count_nonzero(tr.exceeds_limits)),
            "trims_exceeding_limits": self.limit_exceeding_trims(),
            "trim_limits": self.trim_limits_dict(),
            "mean_margin": self.mean_margin,
            "min_margin": self.min_margin,
            "failure_percent": self.failure_percent,
            "controllable": self.controllable,
            "grid_controllable": self.grid_controllable,
            "exact": self.exact_dict(),
            "worst_direction": self.worst_direction.to_dict(channels=self.channels),
            "worst_directions": self.worst(10),
            "seconds": self.seconds,
            "units": "directions and accelerations in SI: n_z in 1 (deviation from hover), rates in rad/s^2",
        }

    def to_npz(self, file: object) -> None:
        """Write the per-direction arrays, the disturbance points and the set (``rms.npz``) to a path or binary file."""
        np.savez_compressed(
            file,
            directions=self.directions,
            a_disturbance=self.a_disturbance,
            a_maneuver=self.a_maneuver,
            a_required=self.a_required,
            a_attainable=self.a_attainable,
            margin=self.margin,
            disturbance_points=self.disturbance.points,
            B=self.ams.B,
            u_min=self.ams.u_min,
            u_max=self.ams.u_max,
            origin=self.ams.origin,
        )


def _evaluate(
    directions: np.ndarray, dist: DisturbanceSet, ams: AttainableMomentSet, req: Requirements
) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, float]]:
    clock = time.perf_counter
    t0 = clock()
    a_d = dist.hull.ray_scale(directions)
    t1 = clock()
    a_m = maneuver_scale(directions, [req.maneuver[c] for c in req.channels])
    t2 = clock()
    a_a = boundary_scale(ams, directions)
    t3 = clock()
    return a_d, a_m, a_a, {"a_disturbance": t1 - t0, "a_maneuver": t2 - t1, "a_attainable": t3 - t2}


def analyse(
    plant: Plant,
    req: Requirements | None = None,
    *,
    tilts: object = None,
    aero: AeroModel | None = None,
    disturbance: DisturbanceSet | None = None,
) -> RMSResult:
    """The whole RMS/AMS comparison for one plant and one set of requirements.

    Parameters
    ----------
    plant : Plant
    req : Requirements, optional
        Default: the paper's requirements in all four channels.
    tilts : array_like, shape (n_rotors,), optional
        Rotor tilts [rad] (default: the plant file's).
    aero : AeroModel, optional
        Default: the plant's committed table or build-up model.
    disturbance : DisturbanceSet, optional
        Reuse a disturbance set computed for the same plant and requirements.

    Returns
    -------
    RMSResult
    """
    req = Requirements() if req is None else req
    clock = time.perf_counter
    dist = disturbance_points(plant, req, aero=aero) if disturbance is None else disturbance
    t0 = clock()
    directions = query_directions(req)
    t1 = clock()
    ams = hover_ams(plant, tilts, req.channels)
    t2 = clock()
    a_d, a_m, a_a, times = _evaluate(directions, dist, ams, req)
    a_r = a_d + a_m  # eq. 30
    seconds = dict(dist.seconds) if disturbance is None else {}
    seconds |= {"directions": t1 - t0, "ams": t2 - t1} | times
    return RMSResult(req.channels, directions, req.directions, a_d, a_m, a_r, a_a, margins(a_a, a_r), dist, ams, req, seconds, plant.name)


def _study_level(task: tuple[Plant, Requirements, DisturbanceSet | None]) -> RMSResult:
    """One row of a study (module level, so executors can ship it to workers)."""
    plant, req, dist = task
    return analyse(plant, req, disturbance=dist)


def _run_levels(tasks: list, map: MapLike | None, progress: Callable[[int], None] | None) -> list[RMSResult]:
    return run_map(_study_level, tasks, map, progress)


def direction_study(
    plant: Plant,
    req: Requirements,
    counts: Sequence[Sequence[int]] = ((6, 6, 12), (12, 12, 24), (24, 24, 48), (48, 48, 96)),
    *,
    map: MapLike | None = None,
    progress: Callable[[int], None] | None = None,
) -> list[tuple[tuple[int, ...], RMSResult]]:
    """Table 1: the same disturbance set, query grids of growing resolution (rows through ``map``, a map-like callable; default serial).

    Parameters
    ----------
    plant : Plant
        The aircraft.
    req : Requirements
        The base requirements; each row changes only the grid directions (``directions="grid"``, ``n_beta``).
    counts : sequence of sequence of int
        The angle counts ``n_beta`` of each row (k - 1 numbers each).
    map : callable, optional
        Map-like callable (``map(func, items)``) that runs the rows; default
        serial in this process.
    progress : callable, optional
        Called as ``progress(1)`` after each row when ``map`` is None.

    Returns
    -------
    list of (tuple of int, RMSResult)
        Each resolution from ``counts`` with its analysis, in the order given.
    """
    dist = disturbance_points(plant, req)
    tasks = [(plant, req.with_(directions="grid", n_beta=tuple(c)), dist) for c in counts]
    return [(tuple(c), r) for c, r in zip(counts, _run_levels(tasks, map, progress))]


def attitude_study(
    plant: Plant,
    req: Requirements,
    counts: Sequence[int] = (2, 5, 10, 20, 40, 80),
    *,
    map: MapLike | None = None,
    progress: Callable[[int], None] | None = None,
) -> list[tuple[int, RMSResult]]:
    """Table 2: the same query directions, attitude grids n_Φ = n_Θ of growing resolution (rows through ``map``, a map-like callable; default serial).

    Parameters
    ----------
    plant : Plant
        The aircraft.
    req : Requirements
        The base requirements; each row changes only the attitude grid (``n_phi = n_theta``).
    counts : sequence of int
        n_Φ = n_Θ of each row.
    map : callable, optional
        Map-like callable (``map(func, items)``) that runs the rows; default
        serial in this process.
    progress : callable, optional
        Called as ``progress(1)`` after each row when ``map`` is None.

    Returns
    -------
    list of (int, RMSResult)
        Each resolution from ``counts`` with its analysis, in the order given.
    """
    tasks = [(plant, req.with_(n_phi=int(n), n_theta=int(n)), None) for n in counts]
    return [(int(n), r) for n, r in zip(counts, _run_levels(tasks, map, progress))]


#: The study kinds :func:`resolution_study` runs.
STUDY_KINDS: tuple[str, ...] = ("directions", "attitude")


def study_levels(req: Requirements, kind: str) -> list:
    """The resolutions of a study: the paper's four grids (4-D; 1/2, 1, 2, 4 × the requirement's in 3-D) or n_Φ = n_Θ."""
    if kind == "attitude":
        return [2, 5, 10, 20, 40, 80]
    if kind != "directions":
        raise InputError(f"study must be one of {', '.join(STUDY_KINDS)}; got {kind!r}")
    if len(req.channels) == 4:
        return [(6, 6, 12), (12, 12, 24), (24, 24, 48), (48, 48, 96)]
    c = req.beta_counts
    return [tuple(max(1, n // 2) for n in c), c, tuple(2 * n for n in c), tuple(4 * n for n in c)]


@dataclass(frozen=True)
class ResolutionStudy:
    """One of the paper's resolution studies (tables 1 and 2): the same analysis at growing resolution.

    Attributes
    ----------
    kind : str
        ``"directions"`` or ``"attitude"``.
    rows : list of (str, RMSResult)
        Each resolution's label (``"12 x 12 x 24"``, ``"10 x 10"``) and result.
    requirements : Requirements
    plant_name : str
    """

    kind: str
    rows: list[tuple[str, RMSResult]]
    requirements: Requirements
    plant_name: str

    def to_dict(self) -> dict[str, object]:
        """JSON-ready: the settings and each row's grid metrics and wall times."""
        return {"plant": self.plant_name, "study": self.kind, "requirements": self.requirements.to_dict(), "rows": [
            {"resolution": label, "n_directions": res.n_directions, "mean_margin": res.mean_margin, "min_margin": res.min_margin,
             "failure_percent": res.failure_percent, "grid_controllable": res.grid_controllable,
             "searched_worst_margin": res.worst_direction.margin, "required_scale": res.exact.required_scale,
             "disturbance_scale": res.exact.disturbance_scale, "controllable": res.controllable,
             "seconds": res.seconds} for label, res in self.rows],
            "notes": {"min_margin": "the grid's minimum of eq. 32 (sampled)",
                      "searched_worst_margin": "eq. 32 minimised over all directions by a search (grid-free)",
                      "controllable": "exact: required_scale >= 1 (every disturbance with every maneuver inside the AMS)"}}

    def csv_rows(self) -> list[list[object]]:
        """A header and one row per resolution (floats as ``repr``, so they read back exactly)."""
        out: list[list[object]] = [["resolution", "n_directions", "mean_margin", "min_margin", "failure_percent",
                                    "searched_worst_margin", "required_scale", "seconds"]]
        for label, res in self.rows:
            out.append([label, res.n_directions, repr(res.mean_margin), repr(res.min_margin), repr(res.failure_percent),
                        repr(res.worst_direction.margin), repr(res.exact.required_scale), repr(sum(res.seconds.values()))])
        return out


def resolution_study(
    plant: Plant, req: Requirements, kind: str, *, map: MapLike | None = None, progress: Callable[[int], None] | None = None
) -> ResolutionStudy:
    """Table 1 (``kind="directions"``) or table 2 (``"attitude"``) of the RMS paper at :func:`study_levels`.

    ``map`` (a map-like callable) runs the rows; default serial with ``progress``.
    """
    levels = study_levels(req, kind)
    if kind == "directions":
        rows = [(" x ".join(str(n) for n in c), r) for c, r in direction_study(plant, req, levels, map=map, progress=progress)]
    else:
        rows = [(f"{n} x {n}", r) for n, r in attitude_study(plant, req, levels, map=map, progress=progress)]
    return ResolutionStudy(kind, rows, req, plant.name)


def plane_sections(result: RMSResult, n_angles: int = 360) -> list[dict[str, object]]:
    """Cross-sections of the sets in every channel-pair plane (for the paper's figure 5).

    For each pair (i, j), ``n_angles`` directions in that plane
    (``s_i cos θ e_i + s_j sin θ e_j``, normalised, with the requirement's
    channel scales) and the disturbance, maneuver and attainable scales along
    them.

    Parameters
    ----------
    result : RMSResult
        The analysis whose disturbance set, AMS and requirements are cut.
    n_angles : int
        Number of directions θ in [0, 2π) per plane.

    Returns
    -------
    list of dict
        One per channel pair (i < j): ``pair`` (two channel names),
        ``directions`` (n_angles, 2) unit in-plane directions, and
        ``a_disturbance``, ``a_maneuver``, ``a_attainable`` of shape (n_angles,).
    """
    req = result.requirements
    k = len(result.channels)
    theta = np.linspace(0.0, 2.0 * np.pi, n_angles, endpoint=False)
    out = []
    for i in range(k):
        for j in range(i + 1, k):
            ci, cj = result.channels[i], result.channels[j]
            d2 = np.column_stack([req.scales[ci] * np.cos(theta), req.scales[cj] * np.sin(theta)])
            d2 /= np.linalg.norm(d2, axis=1)[:, None]
            d = np.zeros((n_angles, k))
            d[:, i], d[:, j] = d2[:, 0], d2[:, 1]
            a_d, a_m, a_a, _ = _evaluate(d, result.disturbance, result.ams, req)
            out.append({"pair": (ci, cj), "directions": d2, "a_disturbance": a_d, "a_maneuver": a_m, "a_attainable": a_a})
    return out

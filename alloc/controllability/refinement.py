"""Adaptive refinement of the disturbance grids around the binding cases (Söpper et al. 2021, eq. 10-19).

The disturbance set of the RMS is the image of a continuous set: every
airspeed on the boundary of the envelope (eq. 7-9), trimmed (eq. 10), and
every attitude of its box (eq. 11-14).  :func:`~alloc.controllability.disturbance.disturbance_points`
samples it on the requirements' grid; the containment scales of
:func:`~alloc.controllability.containment.exact_containment` are exact for
those samples and, since the hull only grows as samples are added, an
**upper** bound on the scales of the continuous set (more points, smaller
scale).

:func:`refine_disturbance` tightens that bound where it matters: it starts
from the requirements' grid, and at each step adds samples around the
disturbance points that attain the binding facet(s) of both scales (the
facet of each scale and its ties, the ``per_facet`` largest supports on
each), at half the spacing the point was last refined with, in all five
parameters (the airspeed's position on the envelope boundary, the two
attitude fractions).  It stops when both scales change by less than
``rtol`` (relative) in ``patience`` consecutive steps, or when a budget
runs out.

What stays sampled: every scale reported is the exact scale of a finite set
of true disturbance points, so it is an upper bound on the continuous
set's scale; the refinement's convergence (the change per step falls below
``rtol``) is evidence, not a proof, that the continuous scale lies close
below.  A lower bound needs an outer bound of the disturbance map over
each envelope cell, which this module does not compute.

Parameters of a sample: ``y`` in normalised envelope coordinates (the
airspeed ``v = y * limits``, with ``max |y_i| = 1`` on the cuboid and
``|y| = 1`` on the ellipsoid), and ``s_phi, s_theta`` in [0, 1], the
position in the attitude box ``[lo, hi]`` of eq. 11-14 (``phi = lo + s (hi - lo)``).
Points are in the channels as deviations from hover (Δn_z in 1, rates in rad/s²).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from itertools import product

import numpy as np

from .._helpers import finite_or_none
from .._result import Result
from .._validate import as_count, as_points, as_vector
from ..aircraft.envelope import cuboid_boundary_points, ellipsoid_boundary_points
from ..aircraft.frames import body_from_control
from ..aircraft.plant import Plant
from ..aircraft.rotors import hover_ams
from ..aircraft.trim import AeroModel, aero_forces_moments, default_aero_model, trim
from ..errors import InputError
from ..geometry.ams import AttainableMomentSet
from .containment import ContainmentResult, exact_containment
from .disturbance import _channel_values, attitude_bounds
from .requirements import Requirements

__all__ = ["REFINE_RTOL", "RefinementResult", "RefinementStep", "disturbance_at", "refine_disturbance"]

#: Default stopping tolerance: both scales change by less than this (relative) per step.
REFINE_RTOL = 1e-6


def _channel_points(plant: Plant, req: Requirements, model: AeroModel, v: np.ndarray, phi: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Eq. 15-19 at airspeeds ``v`` [m/s] (control frame) and attitudes ``phi, theta`` [rad], as deviations from hover."""
    v_b = np.einsum("nij,nj->ni", body_from_control(phi, theta), v)
    force, moment = aero_forces_moments(plant, model, v_b)
    return _channel_values(plant, force, moment, phi, theta, req.channels)  # the one eq. 15-19 of the package


def disturbance_at(
    plant: Plant,
    req: Requirements,
    v_control: object,
    s_phi: object,
    s_theta: object,
    *,
    aero: AeroModel | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Disturbance points at given airspeeds and attitude fractions (trim, eq. 10; attitude box, eq. 11-14; eq. 15-19).

    Parameters
    ----------
    plant : Plant
        The aircraft.
    req : Requirements
        Attitude ranges, overshoots and channels (its grid counts are not used).
    v_control : array_like, shape (n, 3)
        Airspeeds in the control frame [m/s], each trimmed.
    s_phi, s_theta : array_like, shape (n,)
        Positions in the attitude box of each trim, in [0, 1]:
        ``phi = lo + s_phi (hi - lo)`` with ``(lo, hi)`` from
        :func:`~alloc.controllability.disturbance.attitude_bounds`.
    aero : AeroModel, optional
        Default: :func:`~alloc.aircraft.trim.default_aero_model` of the plant.

    Returns
    -------
    points : ndarray, shape (n, k)
        Disturbance accelerations in ``req.channels`` as deviations from hover
        (Δn_z in 1, rates in rad/s²); rows whose trim did not converge are NaN.
    converged : ndarray of bool, shape (n,)
        Whether each airspeed's trim converged.
    phi, theta : ndarray, shape (n,)
        The attitudes [rad] (NaN where the trim did not converge).

    Raises
    ------
    InputError
        If the requirements are not a Requirements, or a fraction is outside [0, 1].
    ShapeError, NonFiniteError
        For malformed arrays (the message names the argument).
    """
    if not isinstance(req, Requirements):
        raise InputError(f"req must be a Requirements; got {type(req).__name__}")
    v = as_points(v_control, 3, "v_control")
    sp, st = as_vector(s_phi, "s_phi", v.shape[0]), as_vector(s_theta, "s_theta", v.shape[0])
    for s, name in ((sp, "s_phi"), (st, "s_theta")):
        bad = np.flatnonzero((s < 0) | (s > 1))
        if bad.size:
            i = int(bad[0])
            raise InputError(f"{name} must lie in [0, 1]; {name}[{i}] is {float(s[i])!r}")
    model = default_aero_model(plant) if aero is None else aero
    tr = trim(plant, v, aero=model)
    ok = np.asarray(tr.converged, bool)
    phi = np.full(v.shape[0], np.nan)
    theta = np.full(v.shape[0], np.nan)
    pts = np.full((v.shape[0], len(req.channels)), np.nan)
    if ok.any():
        p_lo, p_hi = attitude_bounds(tr.phi[ok], req.phi_range_rad, req.overshoot_phi_rad)
        t_lo, t_hi = attitude_bounds(tr.theta[ok], req.theta_range_rad, req.overshoot_theta_rad)
        phi[ok] = p_lo + sp[ok] * (p_hi - p_lo)
        theta[ok] = t_lo + st[ok] * (t_hi - t_lo)
        pts[ok] = _channel_points(plant, req, model, v[ok], phi[ok], theta[ok])
    return pts, ok, phi, theta


@dataclass(frozen=True, repr=False)
class RefinementStep(Result):
    """One step of the refinement: the sample count, both scales and where they bind.

    Attributes
    ----------
    n_points : int
        Disturbance points (hover included) the scales were computed from.
    disturbance_scale, required_scale : float
        Exact scales of those points (:func:`~alloc.controllability.containment.exact_containment`).
    disturbance_case, required_case : dict or None
        The binding point of each scale: ``facet``, ``tied_facets``,
        ``v_control_m_s``, ``phi_deg``, ``theta_deg``, ``point`` (SI channel
        units); None when the scale is infinite.
    n_added : int
        Samples added after this step's scales (0 on the last step).
    """

    n_points: int
    disturbance_scale: float
    required_scale: float
    disturbance_case: dict[str, object] | None
    required_case: dict[str, object] | None
    n_added: int = 0

    def _science(self) -> dict[str, object]:
        """JSON-ready: plain numbers, ``None`` for an infinite scale."""
        return {"n_points": self.n_points, "disturbance_scale": finite_or_none(self.disturbance_scale),
                "required_scale": finite_or_none(self.required_scale), "disturbance_case": self.disturbance_case,
                "required_case": self.required_case, "n_added": self.n_added}


@dataclass(frozen=True, repr=False)
class RefinementResult(Result):
    """The refinement's sequence, its final samples and their exact containment.

    Attributes
    ----------
    steps : list of RefinementStep
        Step 0 is the requirements' grid (the scales ``analyse`` reports).
    exact : ContainmentResult
        Containment of the final points (the last step's scales).
    points : ndarray, shape (p, k)
        Final disturbance points, hover (0) first, deviations from hover.
    v_control : ndarray, shape (p, 3)
        Airspeed of each point [m/s] (0 for hover).
    phi_rad, theta_rad : ndarray, shape (p,)
        Attitude of each point [rad] (0 for hover).
    converged : bool
        Both scales changed by less than ``rtol`` in ``patience`` consecutive steps.
    stop_reason : str
        ``"converged"``, ``"max_steps"`` or ``"max_points"``.
    rtol : float
    n_failed_trims : int
        Airspeeds (grid or added) whose trim did not converge; their points are
        missing, so the scales bound only the converged part of the envelope.
    seconds : dict of str to float
        ``"total"`` wall time [s].
    """

    _timing_fields = ("seconds",)

    steps: list[RefinementStep]
    exact: ContainmentResult
    points: np.ndarray
    v_control: np.ndarray
    phi_rad: np.ndarray
    theta_rad: np.ndarray
    converged: bool
    stop_reason: str
    rtol: float
    n_failed_trims: int
    seconds: dict[str, float] = field(default_factory=dict)

    @property
    def disturbance_scale(self) -> float:
        """Final disturbance scale: an upper bound on that of the continuous envelope × attitude set."""
        return self.exact.disturbance_scale

    @property
    def required_scale(self) -> float:
        """Final required scale: an upper bound on that of the continuous envelope × attitude set."""
        return self.exact.required_scale

    def _science(self) -> dict[str, object]:
        """JSON-ready: the sequence, the final scales, how it stopped, and what the numbers bound."""
        return {"steps": [s.to_dict() for s in self.steps], "disturbance_scale": finite_or_none(self.disturbance_scale),
                "required_scale": finite_or_none(self.required_scale), "n_points": int(self.points.shape[0]),
                "converged": self.converged, "stop_reason": self.stop_reason, "rtol": self.rtol,
                "n_failed_trims": self.n_failed_trims,
                "bound": ("upper: exact scales of sampled true disturbance points; the continuous envelope x attitude set's "
                          "scales are at most these (sampled, not certified from below)")}

    def __repr__(self) -> str:
        s = self.steps
        return (f"RefinementResult({len(s)} steps, {s[0].n_points} -> {s[-1].n_points} points, disturbance_scale "
                f"{s[0].disturbance_scale:.6f} -> {self.disturbance_scale:.6f}, required_scale {s[0].required_scale:.6f} -> "
                f"{self.required_scale:.6f}, {self.stop_reason})")


def _fraction(x: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Position of ``x`` in ``[lo, hi]`` (0 where the interval is a point)."""
    width = hi - lo
    return np.where(width > 0, (x - lo) / np.where(width > 0, width, 1.0), 0.0)


class _Samples:
    """The growing sample set: parameters, refinement level and points (index 0 is hover)."""

    def __init__(self, plant: Plant, req: Requirements, model: AeroModel) -> None:
        self.plant, self.req, self.model = plant, req, model
        self.lim = np.array(req.velocity_limits_m_s, float)
        counts = np.array(req.velocity_counts, float)
        self.base = np.concatenate([2.0 / (counts - 1.0), [1.0 / max(req.n_phi - 1, 1), 1.0 / max(req.n_theta - 1, 1)]])
        k = len(req.channels)
        self.params = np.zeros((1, 5))  # y (3), s_phi, s_theta; hover's row is never refined
        self.level = np.zeros(1, dtype=int)
        self.points = np.zeros((1, k))
        self.v = np.zeros((1, 3))
        self.phi = np.zeros(1)
        self.theta = np.zeros(1)
        self.keys: set[tuple[float, ...]] = set()
        self.failed = 0

    def project(self, y: np.ndarray) -> np.ndarray:
        """Onto the envelope's boundary (normalised): central projection."""
        norm = np.max(np.abs(y), axis=1) if self.req.envelope == "cuboid" else np.linalg.norm(y, axis=1)
        return y / norm[:, None]

    def add(self, params: np.ndarray, level: np.ndarray) -> int:
        """Add the samples not yet present (to 1e-12 in every parameter); returns how many were added."""
        fresh, rows = [], []
        for i, row in enumerate(np.round(params, 12)):
            key = tuple(row.tolist())
            if key not in self.keys:
                self.keys.add(key)
                fresh.append(i)
                rows.append(params[i])
        if not fresh:
            return 0
        par = np.array(rows)
        v = par[:, :3] * self.lim
        pts, ok, phi, theta = disturbance_at(self.plant, self.req, v, par[:, 3], par[:, 4], aero=self.model)
        self.failed += int(np.count_nonzero(~ok))
        self.params = np.vstack([self.params, par[ok]])
        self.level = np.concatenate([self.level, np.asarray(level)[fresh][ok]])
        self.points = np.vstack([self.points, pts[ok]])
        self.v = np.vstack([self.v, v[ok]])
        self.phi = np.concatenate([self.phi, phi[ok]])
        self.theta = np.concatenate([self.theta, theta[ok]])
        return int(np.count_nonzero(ok))

    def grid(self) -> None:
        """The requirements' grid: boundary airspeeds × (trim attitude, n_phi × n_theta attitudes)."""
        req = self.req
        v = cuboid_boundary_points(-self.lim, self.lim, req.velocity_counts) if req.envelope == "cuboid" \
            else ellipsoid_boundary_points(self.lim, req.velocity_counts)
        tr = trim(self.plant, v, aero=self.model)
        ok = np.asarray(tr.converged, bool)
        self.failed += int(np.count_nonzero(~ok))
        v = v[ok]
        p_lo, p_hi = attitude_bounds(tr.phi[ok], req.phi_range_rad, req.overshoot_phi_rad)
        t_lo, t_hi = attitude_bounds(tr.theta[ok], req.theta_range_rad, req.overshoot_theta_rad)
        s_trim = np.column_stack([_fraction(tr.phi[ok], p_lo, p_hi), _fraction(tr.theta[ok], t_lo, t_hi)])
        sp, st = np.meshgrid(np.linspace(0.0, 1.0, req.n_phi), np.linspace(0.0, 1.0, req.n_theta), indexing="ij")
        att = np.column_stack([sp.ravel(), st.ravel()])
        y = v / self.lim
        par = np.vstack([np.column_stack([y, np.clip(s_trim, 0.0, 1.0)]),
                         np.column_stack([np.repeat(y, att.shape[0], axis=0), np.tile(att, (y.shape[0], 1))])])
        self.add(par, np.zeros(par.shape[0], dtype=int))

    def refine(self, index: int) -> int:
        """Samples around sample ``index`` at half its last spacing, in all five parameters; returns how many were added."""
        self.level[index] += 1
        lev = int(self.level[index])
        h = self.base * 0.5**lev
        offsets = np.array([o for o in product((-1.0, 0.0, 1.0), repeat=5) if any(o)]) * h
        par = self.params[index] + offsets
        y = np.clip(par[:, :3], -1.0, 1.0)
        keep = np.linalg.norm(y, axis=1) > 0
        par = np.column_stack([self.project(y[keep]), np.clip(par[keep, 3:], 0.0, 1.0)])
        return self.add(par, np.full(par.shape[0], lev))


def _case(s: _Samples, exact: ContainmentResult, which: str) -> dict[str, object] | None:
    b = exact.required_binding if which == "required" else exact.disturbance_binding
    if b is None:
        return None
    i = b.point_index
    return {"facet": b.facet, "tied_facets": list(b.tied_facets), "point_index": i, "point": s.points[i].tolist(),
            "v_control_m_s": s.v[i].tolist(), "phi_deg": math.degrees(s.phi[i]), "theta_deg": math.degrees(s.theta[i])}


def _binding_samples(s: _Samples, exact: ContainmentResult, normals: np.ndarray, per_facet: int) -> list[int]:
    """The points with the ``per_facet`` largest supports on every binding and tied facet of both scales (hover excluded)."""
    facets: list[int] = []
    for b in (exact.disturbance_binding, exact.required_binding):
        if b is not None:
            facets += [b.facet, *b.tied_facets]
    chosen: list[int] = []
    for j in sorted(set(facets)):
        support = s.points @ normals[j]
        order = np.lexsort((np.arange(support.size), -support))  # largest support first, index order on ties
        chosen += [int(i) for i in order[:per_facet + 1] if i != 0][:per_facet]
    return sorted(set(chosen))


def _relative_change(a: float, b: float) -> float:
    if a == b:
        return 0.0
    if not (math.isfinite(a) and math.isfinite(b)):
        return math.inf
    return abs(a - b) / max(abs(a), abs(b))


def refine_disturbance(
    plant: Plant,
    req: Requirements | None = None,
    *,
    ams: AttainableMomentSet | None = None,
    aero: AeroModel | None = None,
    rtol: float = REFINE_RTOL,
    patience: int = 2,
    per_facet: int = 2,
    max_steps: int = 60,
    max_points: int = 200_000,
) -> RefinementResult:
    """Refine the envelope and attitude samples around the binding cases until both scales settle.

    Parameters
    ----------
    plant : Plant
        The aircraft.
    req : Requirements, optional
        Envelope, attitude grid and channels of the start (default the paper's).
    ams : AttainableMomentSet, optional
        Default: :func:`~alloc.aircraft.rotors.hover_ams` of the plant in ``req.channels``.
    aero : AeroModel, optional
        Default: :func:`~alloc.aircraft.trim.default_aero_model` of the plant.
    rtol : float, optional
        Stop when both scales change by less than this (relative) ``patience``
        steps in a row (default :data:`REFINE_RTOL` = 1e-6).
    patience : int, optional
        Consecutive small steps required (default 2, so a step that adds
        nothing useful once does not end the refinement).
    per_facet : int, optional
        Points refined per binding facet: the ones with the largest support on
        it (default 2).
    max_steps : int, optional
        Budget of refinement steps (default 60).
    max_points : int, optional
        Budget of disturbance points (default 200,000), checked before each
        step's additions (a step adds at most ``243 * per_facet`` points per
        binding facet).

    Returns
    -------
    RefinementResult
        The sequence (step 0: the requirements' grid), the final points and
        their exact containment; every scale is an upper bound on the
        continuous set's.

    Raises
    ------
    InputError
        For a wrong type or a value out of range, naming the argument.
    """
    t0 = time.perf_counter()
    req = Requirements() if req is None else req
    if not isinstance(req, Requirements):
        raise InputError(f"req must be a Requirements; got {type(req).__name__}")
    if ams is None:
        ams = hover_ams(plant, channels=req.channels)
    if not isinstance(ams, AttainableMomentSet):
        raise InputError(f"ams must be an AttainableMomentSet; got {type(ams).__name__}")
    if ams.k != len(req.channels):
        raise InputError(f"ams must have {len(req.channels)} channels (req.channels); got k = {ams.k}")
    if isinstance(rtol, bool) or not isinstance(rtol, (int, float)) or not (0 < rtol < 1):
        raise InputError(f"rtol must be a number in (0, 1); got {rtol!r}")
    patience, per_facet = as_count(patience, "patience", minimum=1), as_count(per_facet, "per_facet", minimum=1)
    max_steps, max_points = as_count(max_steps, "max_steps", minimum=0), as_count(max_points, "max_points", minimum=1)
    model = default_aero_model(plant) if aero is None else aero
    widths = [req.maneuver[c] for c in req.channels]

    s = _Samples(plant, req, model)
    s.grid()
    steps: list[RefinementStep] = []
    quiet, reason = 0, "max_steps"
    while True:
        ex = exact_containment(ams, s.points, widths)
        steps.append(RefinementStep(s.points.shape[0], ex.disturbance_scale, ex.required_scale,
                                    _case(s, ex, "disturbance"), _case(s, ex, "required")))
        if len(steps) > 1:
            prev = steps[-2]
            small = all(_relative_change(a, b) < rtol for a, b in ((prev.disturbance_scale, ex.disturbance_scale),
                                                                    (prev.required_scale, ex.required_scale)))
            quiet = quiet + 1 if small else 0
            if quiet >= patience:
                reason = "converged"
                break
        if len(steps) > max_steps:
            break
        if s.points.shape[0] >= max_points:
            reason = "max_points"
            break
        added = sum(s.refine(i) for i in _binding_samples(s, ex, ams.normals, per_facet))
        steps[-1] = replace(steps[-1], n_added=added)
    return RefinementResult(steps, ex, s.points, s.v, s.phi, s.theta, reason == "converged", reason, float(rtol), s.failed,
                            {"total": time.perf_counter() - t0})


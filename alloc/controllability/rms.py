"""The RMS/AMS comparison (Söpper, Zhang, Bähr, Holzapfel 2021, sections 2.4-2.5): :func:`analyse` and its result.

A plant and its requirements pass through, in this order:

1. :mod:`~alloc.controllability.disturbance`: trim the envelope, deviate the
   attitudes, the disturbance points and their hull (eq. 10-19);
2. :mod:`~alloc.controllability.directions`: the query directions (eq. 20-24);
3. :func:`~alloc.aircraft.rotors.hover_ams`: the rotors' AMS from hover;
4. along every direction ``a_RMS,D`` (the hull), ``a_RMS,M`` (eq. 29),
   ``a_RMS`` (eq. 30), ``a_AMS`` (:func:`alloc.rays.boundary_scale`), the
   margins (eq. 32, :mod:`~alloc.controllability.margins`) and the grid
   criterion (eq. 31);
5. on demand, the exact verdict (:mod:`~alloc.controllability.containment`)
   and the searched worst direction (:mod:`~alloc.controllability.worst_direction`).

All in the generalized-force channels, as deviations from hover (Δn_z = n_z - 1
in 1, angular accelerations in rad/s²).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from .._helpers import finite_or_none
from .._result import Result
from .._ties import tolerant_smallest
from ..aircraft.plant import Plant
from ..aircraft.rotors import hover_ams
from ..aircraft.trim import AeroModel
from ..errors import AllocError
from ..geometry.ams import AttainableMomentSet
from ..rays import boundary_scale
from .containment import ContainmentResult, exact_containment
from .directional import DirectionalCertificate, certify_sets
from .directions import maneuver_scale, query_directions
from .disturbance import DisturbanceSet, disturbance_points
from .margins import GridMetrics, MarginStats, margins
from .requirements import Requirements
from .verdicts import Verdict, finite_or_reason, trim_evidence_reason
from .worst_direction import WorstDirection, worst_margin_direction

if TYPE_CHECKING:
    from matplotlib.figure import FigureBase

__all__ = ["RMSResult", "analyse"]


@dataclass(frozen=True, repr=False)
class RMSResult(GridMetrics, Result):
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
    skip_directional : bool
        When True the certified directional verdict is not computed (it is
        undecided, with that reason); default False.
    """

    _timing_fields = ("seconds",)
    _summary_fields = ("plant_name", "channels", "n_directions", "min_margin", "grid_controllable", "directional_controllable", "controllable")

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
    skip_directional: bool = False

    @property
    def n_directions(self) -> int:
        return int(self.directions.shape[0])

    @property
    def stats(self) -> MarginStats:
        """The paper's grid metrics of equation 32 over the query directions (sampled)."""
        return MarginStats.of(self.margin)

    @property
    def n_trims(self) -> int:
        """Envelope points whose trim entered the disturbance set (converged or not)."""
        return int(self.disturbance.trim.status.size)

    @property
    def n_failed_trims(self) -> int:
        """Of :attr:`n_trims`, those whose trim did not converge (their points are missing from D)."""
        return int(np.count_nonzero(~self.disturbance.trim.converged))

    @property
    def evidence_reason(self) -> str | None:
        """Why every verdict resting on the disturbance set is undecided (failed trims), or None."""
        return trim_evidence_reason(self.n_trims, self.n_failed_trims)

    @property
    def grid_controllable(self) -> bool | None:
        """Equation 31 on the query directions (the paper's verdict, sampled): ``min(a_AMS - a_RMS) >= 0``.

        Only as good as the grid: a thin failing band between grid directions
        is not seen (:attr:`directional_controllable` sees every direction).
        None (undecided) when a trim failed or a margin is not finite.
        """
        return self.grid_verdict.value

    @property
    def grid_verdict(self) -> Verdict:
        """:attr:`grid_controllable` with its numbers: the grid's min and mean margin, its size, the failed trims."""
        slack = float(np.min(self.a_attainable - self.a_required))
        reason = self.evidence_reason or finite_or_reason({"min(a_AMS - a_RMS) over the grid": slack})
        numbers = {"min_margin": self.min_margin, "mean_margin": self.mean_margin, "n_directions": self.n_directions,
                   "failure_percent": self.failure_percent, **self._trim_numbers()}
        return Verdict("grid_controllable", None if reason else bool(slack >= 0), numbers, reason)

    @property
    def failure_measure(self) -> str:
        """What :attr:`failure_percent` counts: the share of the query directions, on the sphere scaled by the channel scales."""
        kind = ("the paper's n-spherical angle grid (eq. 20-24)" if self.direction_kind == "grid"
                else "uniform random directions")
        return (f"percentage of the {self.n_directions:,} query directions with m < 0; the directions are {kind} on the "
                "unit sphere of the scaled channels (each channel divided by its scale), so the percentage is a measure "
                "of that scaled sphere (unscaled directions weigh the channels differently and give another percentage)")

    def _trim_numbers(self) -> dict[str, int]:
        return {"n_trims": self.n_trims, "n_failed_trims": self.n_failed_trims}

    @cached_property
    def exact(self) -> ContainmentResult:
        """Exact containment of the disturbance hull D and of D ⊕ M (maneuver box) in the AMS, by support functions."""
        return exact_containment(self.ams, self.disturbance.points, [self.requirements.maneuver[c] for c in self.channels])

    @property
    def controllable(self) -> bool | None:
        """The containment verdict: every disturbance combined with every maneuver is attainable, ``required_scale >= 1``.

        Exact for the disturbance points given; independent of any direction
        grid; it implies :attr:`directional_controllable` and so
        :attr:`grid_controllable` for every grid.  None (undecided) when a
        trim failed or the scale is not finite.
        """
        return self.containment_verdict.value

    @property
    def containment_verdict(self) -> Verdict:
        """:attr:`controllable` with its numbers: the required and disturbance scales, the points outside, the trims."""
        ex = self.exact
        reason = self.evidence_reason or finite_or_reason({"required_scale": ex.required_scale})
        numbers = {"required_scale": ex.required_scale, "disturbance_scale": ex.disturbance_scale,
                   "disturbance_points_outside": ex.disturbance_points_outside, "n_disturbance_points": ex.n_points,
                   **self._trim_numbers()}
        return Verdict("controllable", None if reason else ex.controllable, numbers, reason)

    @property
    def directional(self) -> DirectionalCertificate | None:
        """The certified interval on min over every direction of eq. 32, or None when it was not computed.

        :func:`alloc.controllability.directional.certify_sets` on the AMS,
        the disturbance hull and the maneuver box; computed on first use and
        kept (about 1-10 s in 4-D, under 1 s in most 3-D cases).  None when a
        trim failed, or when the certificate refuses the sets (hover not
        strictly inside the disturbance hull): :attr:`directional_verdict`
        says why.
        """
        return self._directional_outcome[0]

    @cached_property
    def _directional_outcome(self) -> tuple[DirectionalCertificate | None, str | None]:
        if self.evidence_reason is not None:
            return None, self.evidence_reason
        if self.skip_directional:
            return None, "not computed: the certificate was skipped (skip_directional, or --no-directional)"
        try:
            return certify_sets(self.ams, self.disturbance.hull, [self.requirements.maneuver[c] for c in self.channels]), None
        except AllocError as exc:
            return None, f"the certificate does not apply to these sets: {exc}"

    @property
    def directional_controllable(self) -> bool | None:
        """Eq. 31 over every direction, certified: yes when the interval's lower end is >= 0, no when its upper end is < 0.

        None (undecided) when a trim failed or the interval straddles 0 when
        the certificate's budget ran out.
        """
        return self.directional_verdict.value

    @property
    def directional_verdict(self) -> Verdict:
        """:attr:`directional_controllable` with its numbers: the interval, its gap, the status, the trims."""
        cert, why = self._directional_outcome
        numbers: dict[str, float | int | None] = {"lower": None, "upper": None, "gap": None}
        if cert is None:
            return Verdict("directional_controllable", None, numbers | self._trim_numbers(), why)
        numbers = {"lower": cert.lower, "upper": cert.upper, "gap": cert.gap, **self._trim_numbers()}
        reason = None if cert.verdict is not None else (
            f"the certified interval [{cert.lower:.6g}, {cert.upper:.6g}] straddles 0 (status {cert.status})")
        return Verdict("directional_controllable", cert.verdict, numbers, reason)

    def verdicts(self) -> tuple[Verdict, Verdict, Verdict]:
        """The three verdicts, weakest first: grid, directional, containment (:mod:`alloc.controllability.verdicts`)."""
        return self.grid_verdict, self.directional_verdict, self.containment_verdict

    def verdicts_dict(self) -> dict[str, object]:
        """JSON-ready ``verdicts``: each verdict by name (:meth:`Verdict.to_dict`), the certificate in full."""
        out: dict[str, object] = {v.name: v.to_dict() for v in self.verdicts()}
        cert = self.directional
        out["directional_controllable"] |= {"certificate": None if cert is None else  # type: ignore[operator]
                                            cert.to_dict() | {"witness": dict(zip(self.channels, cert.witness.tolist()))}}
        return out

    @cached_property
    def worst_direction(self) -> WorstDirection:
        """The searched direction of smallest eq.-32 margin (does not depend on the query grid).

        Started from uniform directions, the query directions and the
        directions of the disturbance points, then refined locally
        (:func:`alloc.controllability.worst_direction.worst_margin_direction`).
        """
        req = self.requirements
        starts = np.vstack([self.directions, self.disturbance.points[1:]])
        starts = starts[np.linalg.norm(starts, axis=1) > 0]
        return worst_margin_direction(self.ams, self.disturbance.hull, [req.maneuver[c] for c in self.channels],
                                      [req.scales[c] for c in self.channels], start_directions=starts)

    def exact_dict(self) -> dict[str, object]:
        """JSON-ready exact containment, each binding case traced to its airspeed and attitude."""
        ex = self.exact
        out: dict[str, object] = {"controllable": self.controllable, "disturbance_points_outside": ex.disturbance_points_outside,
                                  "n_disturbance_points": ex.n_points,
                                  "disturbance_scale": finite_or_none(ex.disturbance_scale),
                                  "required_scale": finite_or_none(ex.required_scale)}
        for key, binding in (("binding", ex.required_binding), ("disturbance_binding", ex.disturbance_binding)):
            out[key] = None if binding is None else binding.to_dict() | {"source": self.disturbance.describe(binding.point_index)}
        out["worst_point"] = self.disturbance.describe(ex.worst_point_index) | {"violation": ex.worst_point_violation,
                                                                                 "scale": finite_or_none(ex.worst_point_scale)}
        out["outside_indices"] = [int(i) for i in ex.outside_indices]
        out["definition"] = ("disturbance_scale: largest s with s*D inside the AMS; required_scale: largest s with s*(D + M) "
                             "inside (every disturbance with every maneuver, Minkowski sum); controllable: required_scale >= 1 "
                             "(null, undecided, when a trim failed or the scale is not finite: see verdicts)")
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
        """The envelope points whose trim did not converge (excluded from the disturbance points; ``residual_N`` None when not finite)."""
        tr = self.disturbance.trim
        return [
            {"v_control": tr.v_control[i].tolist(), "status": str(tr.status[i]), "residual_N": finite_or_none(float(tr.residual[i]))}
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
             "n_z": finite_or_none(float(n_z[i])), "limit": str(tr.limit[i]), "ratio": finite_or_none(float(tr.limit_ratio[i]))}
            for i in np.flatnonzero(tr.exceeds_limits)
        ]

    def trim_limits_dict(self) -> dict[str, object]:
        """JSON-ready rotor limits of the trim: the zero-moment thrust [N] and load-factor range and what they mean."""
        tr = self.disturbance.trim
        return {"thrust_N": [finite_or_none(float(x)) for x in tr.thrust_range],
                "n_z": [finite_or_none(x) for x in tr.n_z_range],
                "definition": ("a trim exceeds the limits when the thrust T its force balance (eq. 10) needs lies outside "
                               "[T_min, T_max], the least and most total thrust of rotor inputs omega^2 in "
                               "[omega_min^2, omega_max^2] with zero net moment (the AMS's n_z axis through hover); "
                               "ratio = T / T_max (T / T_min below the range). Such points stay in the disturbance set: "
                               "the disturbance exists whether or not the rotors can hold it")}

    def _science(self) -> dict[str, object]:
        """JSON-ready summary (``rms.json``): settings, grid metrics, the three verdicts, worst directions; SI units.

        ``grid_controllable``, ``directional_controllable`` and
        ``controllable`` are true, false or null (undecided); ``verdicts``
        holds each with its numbers, its reason when undecided and what it
        proves (:meth:`verdicts_dict`).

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
            "failure_percent_measure": self.failure_measure,
            "controllable": self.controllable,
            "grid_controllable": self.grid_controllable,
            "directional_controllable": self.directional_controllable,
            "verdicts": self.verdicts_dict(),
            "exact": self.exact_dict(),
            "worst_direction": self.worst_direction.to_dict(channels=self.channels),
            "worst_directions": self.worst(10),
            "units": "directions and accelerations in SI: n_z in 1 (deviation from hover), rates in rad/s^2",
        }

    def _arrays(self) -> dict[str, np.ndarray]:
        """The per-direction arrays, the disturbance points and the set (``rms.npz``)."""
        return dict(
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

    def plot(self, *, title: str | None = None, fig: FigureBase | None = None) -> FigureBase:
        """The paper's figure 5 (:func:`alloc.plots.draw_rms_cross_sections`): RMS and AMS in every channel-pair plane.

        Parameters
        ----------
        title : str, optional
        fig : matplotlib.figure.Figure or SubFigure, optional
            Where to draw (a new Figure when None).

        Returns
        -------
        matplotlib.figure.FigureBase
            The figure drawn on (``fig``, or a new Figure on matplotlib's
            object API: the user's pyplot backend is not touched).
        """
        from ..plots import draw_rms_cross_sections

        return draw_rms_cross_sections(self, title=title, fig=fig)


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

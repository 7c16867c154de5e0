"""The paper's criterion over every direction, certified: an interval on the minimum of eq. 32 over the sphere.

The RMS paper (Söpper et al. 2021, eq. 29-32) compares, along a direction d,
the attainable extent ``a_AMS(d)`` with the required one
``a_RMS(d) = a_D(d) + a_M(d)`` (disturbance hull plus maneuver box) and calls
the margin ``m(d) = (a_AMS - a_RMS) / a_AMS``.  Eq. 31 holds in every
direction exactly when ``min over the unit sphere of m >= 0``.  This module
proves an interval ``[lower, upper]`` on that minimum, with a witness
direction at ``upper``, for any three polytopes given by H-representations.

The margin in gauges
--------------------
Each extent is the ray scale of a convex polytope ``N x <= b`` (b > 0, the
origin inside): ``a(d) = 1 / g(d)`` with the gauge
``g(d) = max_j n_j . d / b_j``, convex, piecewise linear and positively
homogeneous.  For the maneuver box of half-widths w,
``g_M(d) = max_i |d_i| / w_i``.  Then

    m(d) = 1 - g_A(d) (1 / g_D(d) + 1 / g_M(d)),

homogeneous of degree 0, so any surface around the origin may stand for the
sphere.  Here it is the surface of the maneuver box itself: on its face
``d = w ⊙ (σ e_f + y)``, ``y ∈ [-1, 1]^(k-1)``, ``g_M ≡ 1`` and

    m(y) = 1 - g_A(y) (1 + 1 / g_D(y)),

with ``g_A, g_D`` maxima of affine functions of y.

Where the maximum of ``t (1 + 1/u)`` lies (the vertex-or-edge rule)
------------------------------------------------------------------
Let ``t`` and ``u > 0`` be affine in y on a polytope P and
``F = t (1 + 1/u)`` (so ``m = 1 - F`` on a cell where one piece of each
gauge is active).  ``∂F/∂t = 1 + 1/u > 0``: F has no interior critical
point, so its maximum over P lies on the boundary of the image polygon of P
in the (t, u) plane — at the image of a vertex of P, or inside an image edge,
whose preimage meets an edge of P.  Along an edge ``y0 + s v`` with
``t = t0 + t1 s`` and ``u = u0 + u1 s`` the stationary points solve
``u^2 = (t0 u1 - t1 u0) / t1``.  So the maximum of F over P is the largest
value among P's vertices and those stationary points on P's edges.

The certificate (branch and bound)
----------------------------------
The 2k faces of the maneuver box are split into dyadic boxes in y.  Each box
gets

* a first-order bound: an affine piece varies over a box of half-width h by
  at most ``h ||β||_1``, so ``g_A <= max (ℓ(c) + h ||β||_1)`` and
  ``g_D >= max (ℓ(c) - h ||β||_1)``, whence ``m >= 1 - g_A,hi (1 + 1/g_D,lo)``;
* where that is not enough, a second-order bound: for each attainable piece
  i, on its cell (the part of the box where ℓ_i is the largest attainable
  piece, a polytope cut by the ties of the attainable pieces),
  ``F = ℓ_i (1 + 1/g_D) <= Ψ = ℓ_i (1 + 1/L)`` for any convex combination
  ``L = Σ λ_j ℓ_j`` of the disturbance pieces (L <= g_D, a maximum).  Ψ has
  the form ``t (1 + 1/u)``: its maximum over the cell is computed exactly by
  the vertex-or-edge rule, less ``slope × δ`` with δ a perturbation bound of
  each computed vertex (doubled).  The weights λ are the multipliers of
  the linearised maximisation of ``min_j ℓ_i (1 + 1/ℓ_j)`` over the cell:
  the minimiser's optimal strategy of a matrix game between the pieces and
  the cell's vertices, solved by a small dense simplex
  (:mod:`alloc.controllability.directional_game`).  Any weights give a valid
  bound; these make it exact to second order in h, as they cancel the
  first-order terms at the maximiser.  The enclosing box's weights are tried
  first and the game solved only when they do not settle the box; boxes of
  half-width above ``_SECOND_ORDER_MAX_H`` are split without it (a speed
  setting: there it seldom settles a box).

Boxes whose lower bound exceeds the best value found (``upper``) are dropped;
boxes within ``tol`` of it are kept as final; the rest are split in
2^(k-1).  ``lower`` is the least bound of the final and remaining boxes.
Every bound is lowered by a stated rounding margin
(:data:`ROUNDING_ULPS` ulp of the magnitudes it is computed from), so
``lower`` is a true lower bound of the minimum for the H-representations
given (taken as exact real numbers); ``upper`` is m at the witness,
evaluated in floating point (within ``rounding`` of its exact value).

Layout: this module holds the entry points, the result and the search;
:mod:`alloc.controllability.directional_bounds` the bounds of a level of boxes
and of one box; :mod:`alloc.controllability.directional_game` the weights.

H-representation convention: ``normals @ x <= offsets`` (one row per facet),
x relative to the common reference point (for the RMS: deviations from
hover, Δn_z = n_z - 1 in 1, angular accelerations in rad/s²).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from itertools import product

import numpy as np

from .._helpers import readonly
from .._result import Result
from .._validate import as_count, as_matrix, as_vector
from ..errors import InputError, ShapeError
from ..geometry.ams import AttainableMomentSet
from ..geometry.hull import PointHull
from .directional_bounds import _EPS, _SECOND_ORDER_MAX_A, ROUNDING_ULPS, _Faces, _level_bounds, _margin, _second_order_box
from .worst_direction import _hull_hrep

__all__ = [
    "DEFAULT_TOL",
    "ROUNDING_ULPS",
    "DirectionalCertificate",
    "certify_min_margin",
    "certify_sets",
]

#: Target width of the certified interval ``upper - lower``.
DEFAULT_TOL = 1e-9
#: Most boxes examined before the search stops with status ``"budget_exhausted"``.
DEFAULT_MAX_BOXES = 2_000_000
#: Boxes per axis of each face at the start.
_START_SPLITS = 4
#: Largest box half-width (in face coordinates, faces span [-1, 1]) that gets the second-order bound: on larger
#: boxes it seldom settles the box and costs more than splitting (evtol8 4-D: 1 in 18 boxes settled at 1/32,
#: 1 in 2 at 1/64, 9 in 10 at 1/128).  A speed setting only: every bound is valid at any size.
_SECOND_ORDER_MAX_H = 1.0 / 128


# --------------------------------------------------------------------------- result
@dataclass(frozen=True, repr=False)
class DirectionalCertificate(Result):
    """A proved interval on ``min over the unit sphere of m(d)`` (eq. 32), with a witness direction.

    Attributes
    ----------
    lower : float
        A true lower bound of the minimum (rounding accounted for).
    upper : float
        ``m(witness)``, evaluated in floating point; the minimum is at most
        this plus ``rounding``.
    witness : ndarray, shape (k,)
        Unit direction (channel units) where m equals ``upper``.
    n_boxes : int
        Boxes (spherical patches: cones over boxes of the maneuver box's
        faces) examined.
    n_second_order : int
        Boxes that got the second-order bound (module docstring).
    levels : int
        Depth of the finest split (box half-width ``2^-levels / 4`` of a face).
    status : str
        ``"certified"`` when ``gap <= tol``, ``"budget_exhausted"`` when the
        box budget ran out first (the interval is still proved, only wider).
    tol : float
        The requested gap.
    rounding : float
        The rounding margin at the witness (bound on ``|m_float - m_exact|``).
    seconds : float
        Wall time of the certificate [s].
    """

    _timing_fields = ("seconds",)

    lower: float
    upper: float
    witness: np.ndarray
    n_boxes: int
    n_second_order: int
    levels: int
    status: str
    tol: float
    rounding: float
    seconds: float

    @property
    def gap(self) -> float:
        """``upper - lower`` (>= 0)."""
        return self.upper - self.lower

    @property
    def verdict(self) -> bool | None:
        """Eq. 31 in every direction: True when ``lower >= 0``, False when ``upper + rounding < 0``, else None.

        None (undecided) happens only when the interval straddles 0 when the
        budget runs out: the minimum is within ``gap`` of 0.
        """
        if self.lower >= 0:
            return True
        if self.upper + self.rounding < 0:
            return False
        return None

    @property
    def verdict_text(self) -> str:
        """``"yes"``, ``"no"`` or ``"undecided"`` (see :attr:`verdict`)."""
        v = self.verdict
        return "undecided" if v is None else ("yes" if v else "no")

    def _science(self) -> dict[str, object]:
        """JSON-ready record: plain floats and lists; ``verdict`` is true, false or null (undecided)."""
        return {
            "lower": float(self.lower),
            "upper": float(self.upper),
            "gap": float(self.gap),
            "witness": [float(v) for v in self.witness],
            "verdict": self.verdict,
            "verdict_text": self.verdict_text,
            "status": self.status,
            "tol": float(self.tol),
            "rounding": float(self.rounding),
            "n_boxes": int(self.n_boxes),
            "n_second_order": int(self.n_second_order),
            "levels": int(self.levels),
            "definition": ("interval [lower, upper] on the minimum over all unit directions d of "
                           "m(d) = (a_AMS - a_D - a_M) / a_AMS (eq. 32), proved by branch and bound; "
                           "verdict: eq. 31 in every direction (yes when lower >= 0, no when upper < 0)"),
        }

    def __repr__(self) -> str:
        return (f"DirectionalCertificate(verdict={self.verdict_text}, min m in [{self.lower:.12g}, {self.upper:.12g}], "
                f"gap={self.gap:.3g}, status={self.status!r}, n_boxes={self.n_boxes})")


# --------------------------------------------------------------------------- the search
def _check_hrep(normals: object, offsets: object, name: str, k: int | None) -> tuple[np.ndarray, np.ndarray]:
    n = as_matrix(normals, f"{name}_normals")
    if k is not None and n.shape[1] != k:
        raise ShapeError(f"{name}_normals has {n.shape[1]} columns; expected {k} (one per channel)")
    b = as_vector(offsets, f"{name}_offsets", n.shape[0])
    bad = np.flatnonzero(~(b > 0))
    if bad.size:
        j = int(bad[0])
        raise InputError(f"{name}_offsets[{j}] is {float(b[j])!r}; expected every offset > 0 (the reference point "
                         f"strictly inside the {name} set)")
    return n, b


def _check_bounded(normals: np.ndarray, offsets: np.ndarray, name: str) -> None:
    """Raise unless ``normals @ x <= offsets`` is bounded: ``max ±x_i`` finite for every coordinate (2k LPs)."""
    from scipy.optimize import linprog  # on use: keeps the import of this module light

    k = normals.shape[1]
    for i in range(k):
        for sign in (1.0, -1.0):
            cost = np.zeros(k)
            cost[i] = -sign
            res = linprog(cost, A_ub=normals, b_ub=offsets, bounds=[(None, None)] * k, method="highs")
            if res.status == 3:
                axis = f"{'+' if sign > 0 else '-'}x_{i}"
                raise InputError(f"the {name} set {name}_normals @ x <= {name}_offsets is unbounded along {axis}; "
                                 "expected a bounded polytope around the reference point")


def certify_min_margin(
    attainable_normals: object,
    attainable_offsets: object,
    disturbance_normals: object,
    disturbance_offsets: object,
    maneuver_half_widths: object,
    *,
    tol: float = DEFAULT_TOL,
    max_boxes: int = DEFAULT_MAX_BOXES,
) -> DirectionalCertificate:
    """Prove an interval on ``min over unit d of m(d) = (a_A - a_D - a_M) / a_A`` (eq. 32), with a witness.

    Branch and bound over the faces of the maneuver box (see the module
    docstring): first-order bounds on coarse boxes, second-order bounds (a
    convex combination of the disturbance pieces and the vertex-or-edge
    rule) where a box holds few attainable pieces.

    Parameters
    ----------
    attainable_normals : array_like, shape (F_A, k)
        Facet normals of the attainable set, ``normals @ x <= offsets``
        (x relative to the reference point; any length, need not be unit).
    attainable_offsets : array_like, shape (F_A,)
        Its offsets, all > 0 (reference point strictly inside).
    disturbance_normals : array_like, shape (F_D, k)
        Facet normals of the disturbance set, same convention.
    disturbance_offsets : array_like, shape (F_D,)
        Its offsets, all > 0.
    maneuver_half_widths : array_like, shape (k,)
        Half-widths of the maneuver box ``|x_i| <= w_i`` (eq. 25-29), all > 0,
        in the channels' units (Δn_z in 1, rates in rad/s²).
    tol : float, optional
        Target ``upper - lower``, > 0 (default 1e-9).
    max_boxes : int, optional
        Budget of boxes examined, >= 1.

    Returns
    -------
    DirectionalCertificate

    Raises
    ------
    InputError, ShapeError, NonFiniteError
        For malformed inputs (the message names the argument); an InputError
        also when a set is unbounded along some direction (its gauge is not
        positive there).

    Notes
    -----
    Both polytopes must be bounded (an AMS and a disturbance hull always are)
    and contain the reference point in their interior; k >= 2.
    """
    t_start = time.perf_counter()
    na, ba = _check_hrep(attainable_normals, attainable_offsets, "attainable", None)
    k = na.shape[1]
    if k < 2:
        raise ShapeError(f"attainable_normals has {k} column; expected at least 2 channels")
    nd, bd = _check_hrep(disturbance_normals, disturbance_offsets, "disturbance", k)
    w = as_vector(maneuver_half_widths, "maneuver_half_widths", k)
    bad = np.flatnonzero(~(w > 0))
    if bad.size:
        i = int(bad[0])
        raise InputError(f"maneuver_half_widths[{i}] is {float(w[i])!r}; expected every half-width > 0")
    tol = float(tol)
    if not (math.isfinite(tol) and tol > 0):
        raise InputError(f"tol must be a finite number > 0; got {tol!r}")
    as_count(max_boxes, "max_boxes", minimum=1)

    faces = _Faces(na / ba[:, None], nd / bd[:, None], w)
    n = k - 1
    axis = (np.arange(_START_SPLITS) + 0.5) / _START_SPLITS * 2.0 - 1.0
    start = np.array(list(product(axis, repeat=n)))
    face = np.repeat(np.arange(2 * k), start.shape[0])
    centres = np.tile(start, (2 * k, 1))
    h = 1.0 / _START_SPLITS
    act_a = np.arange(na.shape[0])
    act_d = np.arange(nd.shape[0])
    children = np.array(list(product((-0.5, 0.5), repeat=n)))

    # bounded sets: both gauges > 0 on the whole surface of the maneuver box, proved by the first-order lower
    # bounds of the start boxes where they suffice, else by the LPs (which name the unbounded axis)
    first: dict[str, np.ndarray] | None = _level_bounds(faces, face, centres, h, act_a, act_d, math.inf)
    for name, normals, offsets, key in (("attainable", na, ba, "galo"), ("disturbance", nd, bd, "gdlo")):
        if not np.all(first[key] > 0):
            _check_bounded(normals, offsets, name)
    upper, upper_face, upper_y, upper_round = math.inf, 0, np.zeros(n), 0.0
    final_lower = math.inf
    hints: list[dict[int, tuple[float, np.ndarray]] | None] = [None] * face.size
    n_boxes = n_second_order = level = 0
    status = "certified"
    while True:
        n_boxes += face.size
        b = first if first is not None else _level_bounds(faces, face, centres, h, act_a, act_d, upper)
        first = None  # the start level's bounds (upper = inf then) serve its first pass
        if np.any(b["gdc"] <= 0) or np.any(b["gac"] <= 0):
            which = "disturbance" if np.any(b["gdc"] <= 0) else "attainable"
            raise InputError(f"the {which} set is unbounded along some direction (its gauge is <= 0 there); "
                             "expected a bounded polytope around the reference point")
        mc = _margin(b["gac"], b["gdc"])
        f_c = b["gac"] * (1.0 + 1.0 / b["gdc"])
        i = int(np.argmin(mc))
        if mc[i] < upper:
            upper, upper_face, upper_y = float(mc[i]), int(face[i]), centres[i].copy()
            upper_round = ROUNDING_ULPS * _EPS * (1.0 + float(f_c[i])) * 4
        with np.errstate(divide="ignore"):
            f_hi = b["gahi"] * (1.0 + np.where(b["gdlo"] > 0, 1.0 / b["gdlo"], np.inf))
        m_lo = 1.0 - f_hi - ROUNDING_ULPS * _EPS * (1.0 + f_hi)
        bound = m_lo.copy()
        # the second-order bound on every box the first-order one does not drop
        small = (m_lo <= upper) & (b["na"] <= _SECOND_ORDER_MAX_A) & (b["gdlo"] > 0) & (h <= _SECOND_ORDER_MAX_H)
        for j in np.flatnonzero(small):
            inside = int(face[j]) == upper_face and bool(np.all(np.abs(upper_y - centres[j]) <= h))
            enough = 1.0 - (upper - tol) - 2 * ROUNDING_ULPS * _EPS * (2.0 - upper)
            ex = _second_order_box(faces, int(face[j]), centres[j], h, act_a, act_d,
                                   upper_y if inside else None, hints[j] or {}, enough)
            if ex is None:
                continue
            n_second_order += 1
            lo_j, val_j, y_j, round_j, hints[j] = ex
            bound[j] = max(bound[j], lo_j)
            if val_j < upper:
                upper, upper_face, upper_y, upper_round = val_j, int(face[j]), y_j, round_j
        # a box is dropped when its bound exceeds the best value, kept as final when within tol of it
        # (the best value only decreases, so it stays within tol), split otherwise
        final = (bound <= upper) & (bound >= upper - tol)
        if np.any(final):
            final_lower = min(final_lower, float(bound[final].min()))
        live = bound < upper - tol
        lower = min(upper, final_lower, float(bound[live].min()) if np.any(live) else math.inf)
        if not np.any(live):
            status = "certified" if upper - lower <= tol else "budget_exhausted"
            break
        n_next = int(np.count_nonzero(live)) * children.shape[0]
        if n_boxes + n_next > max_boxes:
            status = "budget_exhausted"
            break
        face, centres = face[live], centres[live]
        hints = [hints[j] for j in np.flatnonzero(live) for _ in range(children.shape[0])]
        act_a, act_d = act_a[b["keep_a"]], act_d[b["keep_d"]]
        h *= 0.5
        centres = (centres[:, None, :] + 2.0 * h * children[None, :, :]).reshape(-1, n)
        face = np.repeat(face, children.shape[0])
        level += 1

    d = faces.direction(upper_face, upper_y[None, :])[0] * w
    witness = d / np.linalg.norm(d)
    return DirectionalCertificate(
        lower=float(lower), upper=float(upper), witness=readonly(witness), n_boxes=int(n_boxes),
        n_second_order=int(n_second_order), levels=int(level), status=status, tol=tol, rounding=float(upper_round),
        seconds=time.perf_counter() - t_start,
    )


def certify_sets(
    ams: AttainableMomentSet,
    hull: PointHull,
    maneuver_half_widths: object,
    *,
    tol: float = DEFAULT_TOL,
    max_boxes: int = DEFAULT_MAX_BOXES,
) -> DirectionalCertificate:
    """:func:`certify_min_margin` for an AMS, a disturbance hull and the maneuver limits (the RMS's sets).

    Parameters
    ----------
    ams : AttainableMomentSet
        ``ams.normals @ (x - ams.origin) <= ams.offsets``.
    hull : PointHull
        Hull of the disturbance points with the AMS's origin as its reference
        point (``RMSResult.disturbance.hull``), full-dimensional with the
        reference point inside.
    maneuver_half_widths : array_like, shape (k,)
        Maneuver limits, > 0 (Δn_z in 1, rates in rad/s²).
    tol : float, optional
        Target gap.
    max_boxes : int, optional
        Budget of boxes.

    Returns
    -------
    DirectionalCertificate
    """
    if not isinstance(ams, AttainableMomentSet):
        raise InputError(f"ams must be an AttainableMomentSet; got {type(ams).__name__}")
    if not isinstance(hull, PointHull):
        raise InputError(f"hull must be an alloc.geometry.hull.PointHull; got {type(hull).__name__}")
    if hull.basis.shape[0] != ams.k:
        raise ShapeError(f"hull lives in R^{hull.basis.shape[0]}; expected R^{ams.k} like the AMS")
    hn, hb = _hull_hrep(hull)
    return certify_min_margin(ams.normals, ams.offsets, hn, hb, maneuver_half_widths, tol=tol, max_boxes=max_boxes)

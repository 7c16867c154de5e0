"""The attainable moment set (AMS) of ``m = B u`` with box-limited inputs."""

from __future__ import annotations

from collections.abc import Callable
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from .._helpers import readonly
from .._tolerances import ORIGIN_TOL, ZERO_OFFSET_TOL
from .._validate import as_directions, as_finite_float, as_matrix, as_points, as_vector
from ..errors import BoundsError, InputError, OriginOutsideError, SetTooLargeError, ShapeError
from . import zonotope as zt

if TYPE_CHECKING:
    from matplotlib.figure import FigureBase

__all__ = ["ORIGIN_TOL", "ZERO_OFFSET_TOL", "AttainableMomentSet", "origin_offsets"]


def origin_offsets(offsets: np.ndarray, size: float) -> tuple[np.ndarray, int]:
    """Facet offsets relative to an origin, with the one tolerance every hover test uses.

    The origin is inside when every offset is at least ``-ORIGIN_TOL * size``;
    offsets at or below ``ZERO_OFFSET_TOL * size`` are rounding noise of an
    origin on that facet and become exactly 0.

    Parameters
    ----------
    offsets : ndarray, shape (F,)
        ``b`` of ``normals @ (x - origin) <= b``.
    size : float
        The set's length scale (:attr:`AttainableMomentSet.size`).

    Returns
    -------
    offsets : ndarray, shape (F,)
        Snapped offsets (meaningful only when the origin is inside).
    outside : int
        Index of the most violated facet when the origin is outside, else -1.
    """
    worst = int(np.argmin(offsets)) if offsets.size else -1
    if worst >= 0 and offsets[worst] >= -ORIGIN_TOL * size:
        worst = -1
    return np.where(offsets <= ZERO_OFFSET_TOL * size, 0.0, offsets), worst


#: The facet normals are (k-1)-fold products of generator lengths, and their norms square them: both must stay
#: within float64's range (about 1e±308), so the (k-1)-fold products are kept within 1e±MAGNITUDE_EXPONENT_LIMIT.
MAGNITUDE_EXPONENT_LIMIT = 140.0


def _check_magnitude(G: np.ndarray) -> None:
    """Refuse generators whose (k-1)-fold products would overflow or underflow float64 (one line, with the fix)."""
    lengths = np.max(np.abs(G), axis=0)  # the largest entry of each column: no squares, no overflow
    nonzero = lengths[lengths > 0]
    if nonzero.size == 0:
        return
    power = max(G.shape[0] - 1, 1)
    high = 10.0 ** (MAGNITUDE_EXPONENT_LIMIT / power)
    if not np.isfinite(nonzero.max()) or nonzero.max() > high or nonzero.min() < 1.0 / high:
        raise InputError(
            f"B (u_max - u_min) / 2 has columns of size {nonzero.min():.3g} to {nonzero.max():.3g}; with k = {G.shape[0]} "
            f"the facet computation needs them within {1 / high:.3g} ... {high:.3g} (their {power}-fold products within "
            f"1e±{MAGNITUDE_EXPONENT_LIMIT:g}): rescale B's rows or the effector units"
        )


def _channel_names(channels: object, k: int) -> tuple[str, ...] | None:
    """``channels`` as a tuple of k non-empty names (None stays None); an InputError names ``channels`` otherwise."""
    if channels is None:
        return None
    if isinstance(channels, str) or not hasattr(channels, "__len__"):
        raise InputError(f"channels must be a sequence of {k} names, one per row of B; got {type(channels).__name__}")
    names = tuple(channels)
    if len(names) != k:
        raise ShapeError(f"channels has {len(names)} names; expected k = {k}, one per row of B")
    bad = [c for c in names if not isinstance(c, str) or not c]
    if bad:
        raise InputError(f"channels must be non-empty strings; got {bad[0]!r}")
    return names


def _unit_texts(units: object) -> dict[str, str] | None:
    """``units`` as a dict of name to unit text (None stays None); an InputError names ``units`` otherwise."""
    if units is None:
        return None
    if not hasattr(units, "items"):
        raise InputError(f"units must be a mapping of names to unit texts; got {type(units).__name__}")
    out = dict(units.items())
    bad = [(key, value) for key, value in out.items() if not isinstance(key, str) or not isinstance(value, str)]
    if bad:
        raise InputError(f"units must map names to unit texts; got {bad[0][0]!r}: {bad[0][1]!r}")
    return out


class AttainableMomentSet:
    """The attainable moment set ``{B u : u_min <= u <= u_max}``, seen from ``origin``.

    The set is a zonotope with centre ``B (u_min + u_max)/2`` and generators
    ``g_j = B_j (u_max_j - u_min_j)/2``.  Its facets are computed in closed form
    from the (k-1)-subsets of generators, never from the 2^m box corners.

    H-representation convention: ``normals @ (x - origin) <= offsets``, one row
    per facet, unit normals, ``offsets >= 0`` because the origin is inside.
    For a flat set (rank-deficient B) the last ``2 (k - rank)`` rows are the
    pairs ``±w`` of an orthonormal basis w of the complement of range(B), with
    offset 0: the equalities that keep x in the set's affine hull.

    Parameters
    ----------
    B : array_like, shape (k, m)
        Effectiveness matrix, k >= 2 generalized forces, m >= 1 effectors.
    u_min, u_max : array_like, shape (m,)
        Effector limits, ``u_min <= u_max``.
    origin : array_like, shape (k,), optional
        The point rays start from, in moment coordinates (default 0), e.g. the
        hover equilibrium.  Must lie in the set (the boundary is allowed).
    channels : sequence of str, length k, optional
        The names of B's rows (as a set file gives them); None: unnamed.
    units : mapping of str to str, optional
        The unit of each channel and quantity (a set file's ``units``
        object, e.g. ``{"n_z": "1", "u": "rad"}``); None: not stated.

    Raises
    ------
    ShapeError, NonFiniteError, BoundsError
        For malformed inputs (``channels`` not k names, ``units`` not a
        mapping of names to unit texts: InputError naming it).
    OriginOutsideError
        If ``origin`` lies outside the set; the message says by how much.
    """

    def __init__(self, B: object, u_min: object, u_max: object, *, origin: object = None, channels: object = None,
                 units: object = None) -> None:
        B = as_matrix(B, "B")
        k, m = B.shape
        if k < 2:
            raise ShapeError(f"B has {k} row; expected at least 2 generalized forces (rows)")
        u_min = as_vector(u_min, "u_min", m)
        u_max = as_vector(u_max, "u_max", m)
        bad = np.flatnonzero(u_min > u_max)
        if bad.size:
            j = int(bad[0])
            raise BoundsError(
                f"u_min must not exceed u_max; effector {j} has u_min = {u_min[j]:.6g} > u_max = {u_max[j]:.6g}"
            )
        origin = np.zeros(k) if origin is None else as_vector(origin, "origin", k)
        self._channels = _channel_names(channels, k)
        self._units = _unit_texts(units)

        self._B = readonly(B, float)
        self._u_min = readonly(u_min, float)
        self._u_max = readonly(u_max, float)
        self._origin = readonly(origin, float)
        self._centre = readonly(B @ (u_min + u_max) / 2.0, float)
        self._generators = readonly(B * ((u_max - u_min) / 2.0), float)
        _check_magnitude(self._generators)
        self._basis = readonly(zt._reduce(self._generators), float)
        self._size = float(max(np.sum(np.linalg.norm(self._generators, axis=0)), np.max(np.abs(self._centre)), 1e-300))
        self._derived: dict[str, object] = {}
        self._check_origin_and_build()

    def to_dict(self) -> dict[str, object]:
        """The set as the JSON-ready dictionary that :func:`alloc.runtime.files.load_set` reads (B, u_min, u_max,
        origin, and ``channels`` and ``units`` when the set has them)."""
        out: dict[str, object] = {
            "B": self.B.tolist(),
            "u_min": self.u_min.tolist(),
            "u_max": self.u_max.tolist(),
            "origin": self.origin.tolist(),
        }
        if self._channels is not None:
            out["channels"] = list(self._channels)
        if self._units is not None:
            out["units"] = dict(self._units)
        return out

    def derived(self, key: str, build: Callable[[], object]) -> object:
        """Return a quantity derived from this set, building it once on first use.

        Used by solvers that precompute per set (triangles, qhull facets, LP
        models); the set itself never changes, so neither does the result.

        Parameters
        ----------
        key : str
            Name of the quantity (unique per kind of precomputation).
        build : callable
            Called with no arguments, only when ``key`` has not been built yet.

        Returns
        -------
        object
            What ``build`` returned the first time for this ``key``.
        """
        if key not in self._derived:
            self._derived[key] = build()
        return self._derived[key]

    # ------------------------------------------------------------------ setup
    def _check_origin_and_build(self) -> None:
        k = self.k
        Q = self._basis
        r = Q.shape[1]
        rel_centre = self._centre - self._origin
        off_hull = rel_centre - Q @ (Q.T @ rel_centre)
        distance = float(np.linalg.norm(off_hull))
        tol = ORIGIN_TOL * self._size
        if distance > tol:
            raise OriginOutsideError(
                f"origin lies outside the set: it is {distance:.6g} away from the set's affine hull "
                f"(the set is flat: rank {r} < {k}); expected a point B u with u_min <= u <= u_max"
            )
        complement = np.linalg.svd(np.eye(k) - Q @ Q.T)[0][:, : k - r] if r < k else np.zeros((k, 0))
        self._too_large = None
        n_facets, peak = zt.facet_build_estimate(r, self.m)
        limit = zt.facet_memory_limit()
        if r >= 2 and peak > limit:
            # Too many facets to build: keep the set usable by LP methods, check hover by an LP instead.
            self._too_large = (
                f"the set's H-representation has up to {n_facets:,} facets (2 C({self.m}, {r - 1})), about "
                f"{peak / 1e9:.3g} GB to build, over the limit of {limit / 1e9:.3g} GB (ALLOC_FACET_MEMORY_LIMIT); "
                "in Python use an LP method (method='lp:highs' or 'auto'); alloc scale and alloc allocate take "
                "--method lp:highs; otherwise fewer effectors or channels, or a higher ALLOC_FACET_MEMORY_LIMIT"
            )
            self._check_origin_by_lp()
            self._reduced = self._normals = self._offsets = None
            return
        if r == 0:
            reduced = zt.ZonotopeFacets(np.zeros((0, 0)), np.zeros(0), np.zeros((0, self.m), dtype=np.int8))
        else:
            reduced = zt.zonotope_facets(Q.T @ self._generators, Q.T @ rel_centre)
            offsets, worst = origin_offsets(reduced.offsets, self._size)
            if worst >= 0:
                n = Q @ reduced.normals[worst]
                raise OriginOutsideError(
                    f"origin lies outside the set by {-reduced.offsets[worst]:.6g} beyond the facet with normal "
                    f"{np.array2string(n, precision=4)}; expected a point B u with u_min <= u <= u_max"
                )
            reduced = zt.ZonotopeFacets(reduced.normals, offsets, reduced.signs)
        self._reduced = reduced
        lifted = Q @ reduced.normals.T if r else np.zeros((k, 0))
        normals = np.concatenate([lifted.T, complement.T, -complement.T])
        offsets = np.concatenate([reduced.offsets, np.zeros(2 * (k - r))])
        self._normals = readonly(normals, float)
        self._offsets = readonly(offsets, float)

    def _check_origin_by_lp(self) -> None:
        """Raise OriginOutsideError unless some u_min <= u <= u_max has B u = origin (HiGHS, rows scaled by the set's size)."""
        from scipy.optimize import linprog

        res = linprog(np.zeros(self.m), A_eq=self._B / self._size, b_eq=self._origin / self._size,
                      bounds=np.column_stack([self._u_min, self._u_max]), method="highs")
        if res.status != 0:
            raise OriginOutsideError(
                "origin lies outside the set: a linear program finds no u_min <= u <= u_max with B u = origin "
                f"({res.message.strip()}); expected a point B u with u_min <= u <= u_max"
            )

    def _facets_built(self) -> None:
        if self._too_large is not None:
            raise SetTooLargeError(self._too_large)

    @property
    def facets_available(self) -> bool:
        """Whether the closed-form facets were built (False past the memory limit: only LP methods apply)."""
        return self._too_large is None

    # ------------------------------------------------------------- attributes
    @property
    def B(self) -> np.ndarray:
        """Effectiveness matrix, shape (k, m), read-only."""
        return self._B

    @property
    def u_min(self) -> np.ndarray:
        """Lower effector limits, shape (m,), read-only."""
        return self._u_min

    @property
    def u_max(self) -> np.ndarray:
        """Upper effector limits, shape (m,), read-only."""
        return self._u_max

    @property
    def origin(self) -> np.ndarray:
        """Reference point rays start from, shape (k,), moment coordinates, read-only."""
        return self._origin

    @property
    def channels(self) -> tuple[str, ...] | None:
        """The names of B's rows, k of them, or None when the set was given none."""
        return self._channels

    @property
    def units(self) -> dict[str, str] | None:
        """The set's units (a copy: channel or quantity name to unit text), or None when it states none."""
        return None if self._units is None else dict(self._units)

    @property
    def k(self) -> int:
        """Number of generalized forces (dimension of the moment space)."""
        return int(self._B.shape[0])

    @property
    def m(self) -> int:
        """Number of effectors."""
        return int(self._B.shape[1])

    @property
    def centre(self) -> np.ndarray:
        """Centre ``B (u_min + u_max)/2`` of the set, shape (k,), absolute coordinates."""
        return self._centre

    @property
    def generators(self) -> np.ndarray:
        """Generators ``B_j (u_max_j - u_min_j)/2`` as columns, shape (k, m)."""
        return self._generators

    @property
    def rank(self) -> int:
        """Dimension of the set (rank of the generators); ``rank < k`` means the set is flat."""
        return int(self._basis.shape[1])

    @property
    def is_flat(self) -> bool:
        """True when the set has no interior in R^k (rank-deficient B or fixed effectors)."""
        return self.rank < self.k

    @property
    def basis(self) -> np.ndarray:
        """Orthonormal basis of the set's direction space range(G), shape (k, rank)."""
        return self._basis

    @property
    def normals(self) -> np.ndarray:
        """Unit facet normals, shape (F, k): ``normals @ (x - origin) <= offsets``."""
        self._facets_built()
        return self._normals

    @property
    def offsets(self) -> np.ndarray:
        """Facet offsets, shape (F,), relative to ``origin``: ``normals @ (x - origin) <= offsets``."""
        self._facets_built()
        return self._offsets

    @property
    def n_facets(self) -> int:
        """Number of facets (in range(B); the equality rows of a flat set not counted)."""
        self._facets_built()
        return int(self._reduced.normals.shape[0])

    @property
    def facets(self) -> zt.ZonotopeFacets:
        """Facets in reduced coordinates (``basis.T @ (x - origin)``), with each facet's generator signs."""
        self._facets_built()
        return self._reduced

    @property
    def size(self) -> float:
        """A length scale of the set: the sum of the generator lengths (or the centre's size)."""
        return self._size

    def plot(self, *, reaches: dict | None = None, title: str | None = None, fig: FigureBase | None = None) -> FigureBase:
        """Draw the set as QCAT's ``vview`` does (:func:`alloc.plots.draw_ams`): a 3-D view (k = 3) and every plane section.

        Parameters
        ----------
        reaches : dict, optional
            Per channel pair ``(i, j)``, each allocator's met demands
            (:class:`~alloc.allocation.plane_reach.PlaneReach` lists).
        title : str, optional
        fig : matplotlib.figure.Figure or SubFigure, optional
            Where to draw (a new Figure on matplotlib's object API when None).

        Returns
        -------
        matplotlib.figure.FigureBase
            The figure drawn on; the axes are named by :attr:`channels` when the set has them.
        """
        from ..plots import draw_ams

        return draw_ams(self, reaches=reaches, title=title, fig=fig)

    def __repr__(self) -> str:
        flat = f", flat (rank {self.rank})" if self.is_flat else ""
        facets = self.n_facets if self.facets_available else "not built (too many)"
        return f"AttainableMomentSet(k={self.k}, m={self.m}, facets={facets}{flat})"

    # ---------------------------------------------------------------- queries
    @cached_property
    def vertices(self) -> np.ndarray:
        """Vertices of the set, shape (V, k), absolute moment coordinates.

        Computed facet by facet (each facet is a lower-dimensional zonotope),
        without enumerating the 2^m box corners.
        """
        Q = self._basis
        if self.rank == 0:
            out = self._centre[None, :].copy()
        else:
            local = zt.zonotope_vertices(Q.T @ self._generators, Q.T @ (self._centre - self._origin))
            out = self._origin + local @ Q.T
        return readonly(out, float)

    @cached_property
    def volume(self) -> float:
        """k-dimensional volume, closed form ``2^k sum_S |det G_S|``; 0 for a flat set."""
        if self.is_flat:
            return 0.0
        return zt.zonotope_volume(self._generators)

    def support(self, directions: object) -> np.ndarray:
        """Support function ``max over x in the set of d . x`` (absolute coordinates).

        Parameters
        ----------
        directions : array_like, shape (n, k) or (k,)

        Returns
        -------
        ndarray, shape (n,)
        """
        d = as_directions(directions, self.k)
        return zt.zonotope_support(self._generators, self._centre, d)

    def contains(self, points: object, *, tol: float | None = None) -> np.ndarray:
        """Whether each point lies in the set, within ``tol``.

        Parameters
        ----------
        points : array_like, shape (n, k) or (k,)
            Absolute moment coordinates.
        tol : float, optional
            Allowed violation of each facet inequality, in moment units
            (default ``1e-9 * size``).

        Returns
        -------
        ndarray of bool, shape (n,)
        """
        pts = as_points(points, self.k)
        tol = ORIGIN_TOL * self._size if tol is None else as_finite_float(tol, "tol")
        if tol < 0:
            raise InputError(f"tol must be non-negative; got {tol}")
        self._facets_built()
        violation = (pts - self._origin) @ self._normals.T - self._offsets
        return np.all(violation <= tol, axis=1)

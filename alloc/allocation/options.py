"""The options of the classic allocators: one frozen options type each, and how options are resolved.

:func:`alloc.allocation.allocate` takes ``method=`` (a name of
:data:`alloc.allocation.registry.ALLOCATORS`) and ``options=``: ``None`` (the defaults), an instance of the
method's options class, or a mapping of option names to values.  A name the
method does not know is an error that lists the names it does know; nothing
is silently ignored.

Conventions shared by every method
----------------------------------
Demands ``d`` are moments relative to ``ams.origin`` (shape (n, k)); the
allocators aim at the absolute moment ``v = origin + d``.  The linear
allocators work around a *reference command* ``u_o``::

    u_o = u_pref + P_W (origin - B u_pref),    P_W = W^-1/2 pinv(B W^-1/2),

the command nearest (in the weighted norm) to the preferred command
``u_pref`` that produces the origin; when that command lies outside the
limits, ``u_o`` is instead the nearest command that produces the origin
*within* the limits (a small QP solved once per set), so the zero demand is
always met.  ``u_pref`` defaults to 0 moved into
``[u_min, u_max]`` (neutral surfaces; idle rotors), so for an aircraft with
``origin = 0`` and ``0`` within its limits ``u_o = 0`` (as in QCAT's
``vview`` and Bodson's comparisons), and for rotors ``u = ω²`` in
``[ω_min², ω_max²]`` with the hover origin ``u_o`` is the minimum-norm hover
command (equal thrust for a symmetric layout).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields

from ..errors import InputError

__all__ = [
    "SATURATIONS",
    "CgiOptions",
    "DaisyOptions",
    "DirectOptions",
    "PinvOptions",
    "RpiOptions",
    "WlsOptions",
    "WpinvOptions",
    "build_options",
]

#: Saturation treatments of the pseudo-inverse methods.
SATURATIONS: tuple[str, ...] = ("clip", "scale")


@dataclass(frozen=True)
class PinvOptions:
    """Options of ``"pinv"``: ``u = u_o + pinv(B) d``, then a saturation treatment.

    Attributes
    ----------
    saturation : {"clip", "scale"}
        ``"clip"``: each effector is clipped to its limits (the direction of
        the produced moment may change).  ``"scale"``: the command is scaled
        back along ``pinv(B) d`` to the largest ``s <= 1`` with
        ``u_o + s pinv(B) d`` within limits, so the moment keeps the demand's
        direction (``achieved = s d``).
    u_pref : array_like, shape (m,), optional
        Preferred command the reference ``u_o`` is derived from (module docstring).
    """

    saturation: str = "clip"
    u_pref: object = None


@dataclass(frozen=True)
class WpinvOptions:
    """Options of ``"wpinv"``: weighted pseudo-inverse ``P_W = W^-1 B' (B W^-1 B')^-1``.

    ``P_W d`` is the command change of least ``sum_j w_j du_j^2`` that produces ``d``.

    Attributes
    ----------
    weights : array_like, shape (m,)
        Positive weights ``w_j`` (required); a large weight keeps that effector still.
    saturation : {"clip", "scale"}
        As in :class:`PinvOptions`.
    u_pref : array_like, shape (m,), optional
    """

    weights: object = None
    saturation: str = "clip"
    u_pref: object = None


@dataclass(frozen=True)
class RpiOptions:
    """Options of ``"rpi"`` and ``"rpi-best"``: Bodson's redistributed pseudo-inverse (Virnig & Bodden 1994; Bodson 2002).

    Start from ``u_o + P_W d``; every effector beyond a limit is set to that
    limit and removed, and the moment still missing is *redistributed* over
    the free effectors by their (weighted) pseudo-inverse, added to their
    current values; repeat until no free effector violates a limit, none is
    left, or ``max_iter`` passes.  ``"rpi"`` answers with the last iterate,
    clipped, as the source does; ``"rpi-best"`` with the best (least moment
    error) of the clipped iterates, so never worse than ``pinv`` with
    clipping, which is its first iterate.

    Attributes
    ----------
    weights : array_like, shape (m,), optional
        Positive weights of the pseudo-inverses (default all 1).
    u_pref : array_like, shape (m,), optional
    max_iter : int, optional
        Passes allowed (default m, enough to saturate every effector).
    """

    weights: object = None
    u_pref: object = None
    max_iter: int | None = None


@dataclass(frozen=True)
class CgiOptions:
    """Options of ``"cgi"`` and ``"cgi-best"``: cascaded generalized inverse (Bordignon 1996; QCAT ``cgi_alloc``).

    As ``"rpi"``, but after each pass the free effectors are *re-solved* from
    the reference: ``u_F = u_o,F + P_W,F (v - B_S u_S - B_F u_o,F)``, the
    command of least weighted distance from ``u_o`` given the saturated ones
    (QCAT's cgi with ``ud = u_o``).  ``"cgi"`` answers with the last iterate,
    as ``cgi_alloc`` does; ``"cgi-best"`` with the best clipped iterate.

    Attributes
    ----------
    weights : array_like, shape (m,), optional
    u_pref : array_like, shape (m,), optional
    max_iter : int, optional
        Passes allowed (default m).
    """

    weights: object = None
    u_pref: object = None
    max_iter: int | None = None


@dataclass(frozen=True)
class DaisyOptions:
    """Options of ``"daisy"``: daisy chaining of effector groups in priority order.

    Group 1 is allocated by its (weighted) pseudo-inverse around ``u_o`` and
    clipped; the moment it leaves unproduced goes to group 2, and so on.
    Effectors in no group stay at ``u_o``.

    Attributes
    ----------
    groups : sequence of sequences of int
        Disjoint effector index groups, highest priority first (required).
    weights : array_like, shape (m,), optional
    u_pref : array_like, shape (m,), optional
    """

    groups: Sequence[Sequence[int]] | None = None
    weights: object = None
    u_pref: object = None


@dataclass(frozen=True)
class WlsOptions:
    """Options of ``"wls"``: weighted least squares by an active-set method (QCAT ``wls_alloc`` semantics).

    Solves ``min ||W_u (u - u_d)||^2 + gamma ||W_v (B u - v)||^2`` subject to
    ``u_min <= u <= u_max``, with ``v = origin + d``, exactly (finite number
    of working-set changes), starting from ``u0`` and the working set ``W0``.

    Attributes
    ----------
    Wu : array_like, shape (m, m) or (m,), optional
        Command weighting (a vector is a diagonal); default identity.  Must be non-singular.
    Wv : array_like, shape (k, k) or (k,), optional
        Moment weighting; default identity.
    ud : array_like, shape (m,), optional
        Desired command; default the reference ``u_o`` (so a zero demand gives ``u_o``).
    gamma : float
        Weight of the moment error (QCAT default 1e6).  The moment error of
        an attainable demand is O(1/gamma), not 0.
    max_iter : int
        Working-set changes allowed per demand (QCAT default 100).
    u0 : array_like, shape (m,) or (n, m), optional
        Starting point; default the middle of the limits (QCAT).  Moved into
        the limits, and onto the bound of each effector in ``W0``.
    W0 : array_like of int, shape (m,) or (n, m), optional
        Starting working set: -1 at ``u_min``, +1 at ``u_max``, 0 free
        (default all free).  :func:`alloc.allocation.simulate` passes the
        previous frame's final set (hot start).
    """

    Wu: object = None
    Wv: object = None
    ud: object = None
    gamma: float = 1e6
    max_iter: int = 100
    u0: object = None
    W0: object = None


@dataclass(frozen=True)
class DirectOptions:
    """Options of ``"direct"``: :func:`alloc.allocation.direct_allocation`.

    Attributes
    ----------
    solver : str
        ``"hrep"`` (closed-form facets, default), ``"auto"`` or an LP method
        name: a solver of :data:`alloc.allocation.direct.DIRECT_SOLVERS`.
    """

    solver: str = "hrep"


def build_options(method: str, cls: type, options: object) -> object:
    """The options instance of class ``cls`` for ``method`` from None, an instance, or a mapping of names.

    Parameters
    ----------
    method : str
        The allocator's name (for the messages).
    cls : type
        Its options dataclass.
    options : None, ``cls`` instance or mapping

    Raises
    ------
    InputError
        Options of another method's type, a mapping with unknown names, or a
        value of the wrong kind for ``saturation``.
    """
    allowed = [f.name for f in fields(cls)]
    if options is None:
        opts = cls()
    elif isinstance(options, cls):
        opts = options
    elif isinstance(options, Mapping):
        unknown = [str(key) for key in options if key not in allowed]
        if unknown:
            raise InputError(
                f"unknown option(s) {', '.join(repr(u) for u in unknown)} for method {method!r}; "
                f"allowed: {', '.join(allowed)}"
            )
        opts = cls(**dict(options))
    elif dataclasses.is_dataclass(options):
        raise InputError(
            f"options for method {method!r} must be {cls.__name__} (or a mapping of {', '.join(allowed)}); "
            f"got {type(options).__name__}"
        )
    else:
        raise InputError(
            f"options for method {method!r} must be None, {cls.__name__} or a mapping; got {type(options).__name__}"
        )
    saturation = getattr(opts, "saturation", None)
    if saturation is not None and saturation not in SATURATIONS:
        raise InputError(f"saturation must be one of {', '.join(SATURATIONS)}; got {saturation!r}")
    return opts

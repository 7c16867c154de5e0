"""Airspeed envelopes in the control frame and their boundary query points (paper eq. 7-9, fig. 3)."""

from __future__ import annotations

from itertools import product

import numpy as np

from .._validate import as_vector
from ..errors import InputError

__all__ = ["cuboid_boundary_points", "ellipsoid_boundary_points"]


def _counts(counts: object) -> tuple[int, int, int]:
    try:
        n = tuple(int(c) for c in counts)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        raise InputError(f"counts must be three integers (n_u, n_v, n_w); got {counts!r}") from None
    if len(n) != 3 or any(c < 2 for c in n) or any(int(c) != c for c in counts):  # type: ignore[union-attr]
        raise InputError(f"counts must be three integers >= 2 (n_u, n_v, n_w); got {counts!r}")
    from ..runtime.memory import require_memory

    require_memory(f"counts {list(n)} ({n[0] * n[1] * n[2]:,} grid points)", n[0] * n[1] * n[2], 1_000,
                   advice="ask for fewer points per axis")
    return n  # type: ignore[return-value]


def _unit_cube_boundary(counts: tuple[int, int, int]) -> np.ndarray:
    axes = [np.linspace(-1.0, 1.0, c) for c in counts]
    grid = np.array(list(product(*axes)))
    on_boundary = np.any(np.isclose(np.abs(grid), 1.0), axis=1)
    return grid[on_boundary]


def cuboid_boundary_points(lower: object, upper: object, counts: object = (5, 5, 5)) -> np.ndarray:
    """Linearly spaced points on the boundary of a cuboid airspeed envelope.

    Parameters
    ----------
    lower, upper : array_like, shape (3,)
        ``(u, v, w)`` limits in the control frame [m/s], lower < upper.
    counts : (int, int, int)
        Grid points per axis (n_u, n_v, n_w), each >= 2; the points of the
        n_u x n_v x n_w grid on the surface are kept (5 x 5 x 5 gives 98).

    Returns
    -------
    ndarray, shape (n_V, 3)
        Air velocities ``V_C`` [m/s].
    """
    lo, hi = as_vector(lower, "lower", 3), as_vector(upper, "upper", 3)
    if np.any(lo >= hi):
        j = int(np.flatnonzero(lo >= hi)[0])
        raise InputError(f"lower must be below upper on every axis; axis {j} has {lo[j]} >= {hi[j]}")
    unit = _unit_cube_boundary(_counts(counts))
    return (lo + hi) / 2 + unit * (hi - lo) / 2


def ellipsoid_boundary_points(semi_axes: object, counts: object = (5, 5, 5), centre: object = (0.0, 0.0, 0.0)) -> np.ndarray:
    """Points on an ellipsoidal airspeed envelope: the cuboid's boundary points projected radially.

    Parameters
    ----------
    semi_axes : array_like, shape (3,)
        Semi-axes along u, v, w [m/s], positive.
    counts : (int, int, int)
        As for :func:`cuboid_boundary_points`.
    centre : array_like, shape (3,)
        Centre of the ellipsoid [m/s].

    Returns
    -------
    ndarray, shape (n_V, 3)
        Points with ``sum(((V - centre) / semi_axes)^2) = 1``.
    """
    a = as_vector(semi_axes, "semi_axes", 3)
    if np.any(a <= 0):
        raise InputError(f"semi_axes must be positive; got {a.tolist()}")
    c = as_vector(centre, "centre", 3)
    unit = _unit_cube_boundary(_counts(counts))
    unit = unit / np.linalg.norm(unit, axis=1)[:, None]
    return c + unit * a

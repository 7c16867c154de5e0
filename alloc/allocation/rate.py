"""Rate limits and demand sequences, with the semantics of QCAT's ``alloc_sim``.

In a digital controller with frame time ``dt`` a rate limit is a position
limit that moves with the last command: frame t allows

    lo_t = max(u_min, u_prev + r_min dt),   hi_t = min(u_max, u_prev + r_max dt),

(for symmetric limits ``r_min = -r``, ``r_max = r``).  :func:`simulate`
allocates each frame's demand within these bounds and clips the command to
them; the WLS allocator is hot-started from the previous frame's command and
working set (QCAT's default, ``hot_start=True``).  Direct allocation, as in
``alloc_sim``, allocates within the position limits and is then clipped.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .._result import Result
from .._validate import as_finite_float, as_matrix, as_points, as_vector
from ..errors import InputError, ShapeError
from ..geometry.ams import AttainableMomentSet
from ._core import check_bounds
from .allocate import Prepared, default_tol

if TYPE_CHECKING:
    from collections.abc import Sequence

    from matplotlib.figure import FigureBase

__all__ = ["SimulationResult", "check_rate_limits", "frame_bounds", "rate_limited_ams", "simulate"]


def check_rate_limits(rate_limits: object, m: int) -> tuple[np.ndarray, np.ndarray]:
    """``(r_min, r_max)`` from ``rate_limits`` of shape (m,) (symmetric, >= 0) or (m, 2) (``[r_min <= 0, r_max >= 0]``)."""
    arr = np.asarray(rate_limits, dtype=float) if rate_limits is not None else None
    if arr is None:
        raise InputError("rate_limits is required: m positive rates (units of u per second)")
    if arr.ndim == 1:
        r = as_vector(arr, "rate_limits", m)
        if np.any(r < 0.0):
            j = int(np.flatnonzero(r < 0.0)[0])
            raise InputError(f"rate_limits must be non-negative; effector {j} has {r[j]:.6g}")
        return -r, r
    mat = as_matrix(arr, "rate_limits")
    if mat.shape != (m, 2):
        raise ShapeError(f"rate_limits has shape {mat.shape}; expected ({m},) or ({m}, 2)")
    if np.any(mat[:, 0] > 0.0) or np.any(mat[:, 1] < 0.0):
        raise InputError("rate_limits of shape (m, 2) must hold [r_min <= 0, r_max >= 0] per effector")
    return mat[:, 0].copy(), mat[:, 1].copy()


def _dt(dt: object) -> float:
    value = as_finite_float(dt, "dt")
    if value <= 0.0:
        raise InputError(f"dt must be positive (seconds); got {value:.6g}")
    return value


def frame_bounds(
    u_min: np.ndarray, u_max: np.ndarray, u_prev: np.ndarray, rate_limits: object, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of one frame: ``max(u_min, u_prev + r_min dt)`` and ``min(u_max, u_prev + r_max dt)``.

    Parameters
    ----------
    u_min, u_max : ndarray, shape (m,)
    u_prev : array_like, shape (m,)
        The previous command.
    rate_limits : array_like, shape (m,) or (m, 2)
        Units of u per second.
    dt : float
        Frame time, seconds.

    Returns
    -------
    lo, hi : ndarray, shape (m,)
        ``lo <= hi`` whenever ``u_prev`` is within ``[u_min, u_max]``.
    """
    m = u_min.shape[0]
    u_prev = as_vector(u_prev, "u_prev", m)
    r_min, r_max = check_rate_limits(rate_limits, m)
    dt = _dt(dt)
    lo = np.maximum(u_min, u_prev + r_min * dt)
    hi = np.minimum(u_max, u_prev + r_max * dt)
    check_bounds(lo, hi)
    return lo, hi


def rate_limited_ams(
    ams: AttainableMomentSet, u_prev: object, rate_limits: object, dt: float
) -> AttainableMomentSet:
    """The attainable set of one frame: ``{B u : lo <= u <= hi}`` with the rate-limited bounds.

    Parameters
    ----------
    ams : AttainableMomentSet
    u_prev : array_like, shape (m,)
        The previous command, within the position limits.
    rate_limits : array_like, shape (m,) or (m, 2)
    dt : float

    Returns
    -------
    AttainableMomentSet
        With ``origin = B u_prev`` (the moment of the previous command,
        always in the frame's set); its H-representation is relative to that.
    """
    if not isinstance(ams, AttainableMomentSet):
        raise InputError(f"ams must be an AttainableMomentSet; got {type(ams).__name__}")
    u_prev = as_vector(u_prev, "u_prev", ams.m)
    if np.any(u_prev < ams.u_min) or np.any(u_prev > ams.u_max):
        raise InputError("u_prev must lie within [u_min, u_max]")
    lo, hi = frame_bounds(ams.u_min, ams.u_max, u_prev, rate_limits, dt)
    return AttainableMomentSet(ams.B, lo, hi, origin=ams.B @ u_prev)


@dataclass(frozen=True, repr=False)
class SimulationResult(Result):
    """A rate-limited allocation of a demand sequence.

    Attributes
    ----------
    method : str
    t : ndarray, shape (T,)
        Frame times ``dt * arange(T)``, seconds.
    u : ndarray, shape (T, m)
    achieved : ndarray, shape (T, k)
        ``B u - origin``.
    error : ndarray, shape (T,)
        ``||B u - (origin + demand)||``.
    status : ndarray of str, shape (T,)
    iterations : ndarray of int, shape (T,)
    lower, upper : ndarray, shape (T, m)
        The bounds of each frame.
    seconds : ndarray, shape (T,)
        Solve time of each frame (a timing: under ``"timings"`` in :meth:`to_dict`).
    """

    method: str
    t: np.ndarray
    u: np.ndarray
    achieved: np.ndarray
    error: np.ndarray
    status: np.ndarray
    iterations: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    seconds: np.ndarray

    _timing_fields = ("seconds",)
    _summary_fields = ("method", "n_frames", "n_met")

    @property
    def n_frames(self) -> int:
        """Number of frames T."""
        return int(self.t.shape[0])

    @property
    def n_met(self) -> int:
        """Frames whose demand was met within the tolerance."""
        return int(np.count_nonzero(self.status == "met"))

    def plot(self, demands: object, *, channels: Sequence[str] | None = None, title: str | None = None, fig: FigureBase | None = None) -> FigureBase:
        """Achieved against demanded per channel, and each input inside its moving limits (:func:`alloc.plots.draw_simulation`).

        Parameters
        ----------
        demands : array_like, shape (T, k)
            The demanded sequence the run was given (relative to the origin, as :attr:`achieved`).
        channels : sequence of str, optional
            Channel names (``x1, x2, ...`` when None).
        title : str, optional
        fig : matplotlib.figure.Figure or SubFigure, optional
            Where to draw (a new Figure when None).

        Returns
        -------
        matplotlib.figure.FigureBase
            The figure drawn on (``fig``, or a new Figure on matplotlib's
            object API: the user's pyplot backend is not touched).
        """
        from ..plots import draw_simulation

        return draw_simulation(self, demands, channels=channels, title=title, fig=fig)


def simulate(
    ams: AttainableMomentSet,
    demands: object,
    *,
    method: str,
    rate_limits: object,
    dt: float,
    options: object = None,
    u0: object = None,
    hot_start: bool = True,
    tol: float | None = None,
) -> SimulationResult:
    """Allocate a sequence of demands frame by frame under position and rate limits.

    Parameters
    ----------
    ams : AttainableMomentSet
    demands : array_like, shape (T, k)
        One demand per frame, relative to ``ams.origin``.
    method : str
        Allocator method name.
    rate_limits : array_like, shape (m,) or (m, 2)
        Units of u per second: symmetric rates, or ``[r_min, r_max]`` rows.
    dt : float
        Frame time, seconds.
    options : optional
        The method's options.
    u0 : array_like, shape (m,), optional
        Command before the first frame (within the limits).  Default: the
        first demand allocated under the position limits only (as QCAT).
    hot_start : bool
        For the methods that take a start (WLS): start each frame from the
        previous command and working set.
    tol : float, optional
        Moment error counted as met (default ``1e-6 * ams.size``).

    Returns
    -------
    SimulationResult
    """
    prepared = Prepared(ams, method, options)
    d = as_points(demands, ams.k, "demands")
    tol = default_tol(ams, tol)
    r_min, r_max = check_rate_limits(rate_limits, ams.m)
    step = _dt(dt)
    T, m = d.shape[0], ams.m
    if u0 is None:
        first = prepared.solve(d[:1])
        u_prev = first.u[0]
        W_prev = None if first.working_set is None else first.working_set[0]
    else:
        u_prev = as_vector(u0, "u0", m)
        if np.any(u_prev < ams.u_min) or np.any(u_prev > ams.u_max):
            raise InputError("u0 must lie within [u_min, u_max]")
        W_prev = None
    u = np.empty((T, m))
    lower = np.empty((T, m))
    upper = np.empty((T, m))
    iterations = np.empty(T, dtype=np.int64)
    flags = np.empty(T, dtype=object)
    seconds = np.empty(T)
    clock = time.perf_counter
    for i in range(T):
        lo = np.maximum(ams.u_min, u_prev + r_min * step)
        hi = np.minimum(ams.u_max, u_prev + r_max * step)
        start_u = start_W = None
        if hot_start and prepared.hot_start:
            start_u = u_prev
            start_W = W_prev
        t0 = clock()
        out = prepared.solve(d[i : i + 1], lo=lo, hi=hi, u0=start_u, W0=start_W)
        seconds[i] = clock() - t0
        u[i] = np.clip(out.u[0], lo, hi)
        lower[i], upper[i] = lo, hi
        iterations[i] = out.iterations[0]
        flags[i] = out.flag[0]
        u_prev = u[i]
        if out.working_set is not None:
            W_prev = out.working_set[0]
    achieved = u @ ams.B.T - ams.origin
    error = np.linalg.norm(achieved - d, axis=1)
    status = np.where(error <= tol, "met", "unmet").astype(object)
    status[flags != ""] = flags[flags != ""]
    return SimulationResult(
        method, step * np.arange(T), u, achieved, error, status.astype(str), iterations, lower, upper, seconds
    )

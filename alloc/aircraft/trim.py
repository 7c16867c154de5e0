"""Hover trim over an airspeed envelope (Söpper et al. 2021, equation 10).

For an air velocity ``V_C`` in the control frame, find pitch Θ, roll Φ and the
total hover thrust T (along body -z) such that

    F_A(Θ, Φ, V_C) + (0, 0, -T) + m g (-sin Θ, cos Θ sin Φ, cos Θ cos Φ) = 0.

The z equation gives T in closed form; Θ and Φ are found by a damped Newton
iteration on the x and y equations, vectorised over all points, with a
central-difference Jacobian.  Every point reports its residual [N] and status;
none is dropped.  A solved balance is then held against what the rotors can
give: the thrust T must lie in the range of total thrust the rotors produce
with zero net moment (:func:`thrust_limits`), otherwise the point's status is
``"exceeds_limits"`` (see :func:`trim`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .._result import Result
from ..errors import InputError
from .frames import body_from_control, flow_angles, gravity_body
from .plant_model import Plant

__all__ = ["TRIM_STATUSES", "AeroModel", "NoAero", "TrimResult", "aero_forces_moments", "default_aero_model", "thrust_limits", "trim"]

#: Every status a trim point can have, from trimmed to the balance not solved (:func:`trim` gives the last that applies).
TRIM_STATUSES: tuple[str, ...] = ("converged", "exceeds_limits", "negative_thrust", "not_converged")

#: Newton's finite-difference step in Θ and Φ [rad].
FD_STEP = 1e-6


class AeroModel(Protocol):
    """Anything that gives body-axis coefficients (C_X, C_Y, C_Z, C_l, C_m, C_n) for α, β [rad]."""

    def coefficients(self, alpha_rad: np.ndarray, beta_rad: np.ndarray) -> np.ndarray:
        """Body-axis coefficients about the CG for each flow-angle pair.

        Parameters
        ----------
        alpha_rad : array_like, shape (n,) or scalar
            Angle of attack [rad].
        beta_rad : array_like, shape (n,) or scalar
            Sideslip [rad] in [-π/2, π/2].

        Returns
        -------
        ndarray, shape (n, 6)
            ``C_X, C_Y, C_Z, C_l, C_m, C_n`` (``F = q S_ref (C_X, C_Y, C_Z)``,
            ``M = q S_ref (s C_l, c̄ C_m, s C_n)``).
        """
        ...


class NoAero:
    """The aerodynamics of a plant without aerodynamic surfaces: all coefficients zero."""

    def coefficients(self, alpha_rad: np.ndarray, beta_rad: np.ndarray) -> np.ndarray:
        """All six coefficients zero.

        Parameters
        ----------
        alpha_rad : array_like, shape (n,) or scalar
            Angle of attack [rad]; only its size is used.
        beta_rad : array_like, shape (n,) or scalar
            Sideslip [rad]; not used.

        Returns
        -------
        ndarray, shape (n, 6)
            Zeros, one row per element of ``alpha_rad``.
        """
        return np.zeros((np.asarray(alpha_rad).size, 6))


def default_aero_model(plant: Plant) -> AeroModel:
    """The plant's aerodynamics by its geometry: :func:`alloc.aircraft.aero_source.aero_model` ``(plant)[0]``.

    A committed table whose recorded geometry fingerprint matches the plant's,
    else a table cached for that fingerprint, else a table built now for the
    plant (and cached); :class:`NoAero` without an ``[aero]`` table.  Never
    chosen by the plant's name.
    """
    from .aero_source import aero_model

    return aero_model(plant)[0]


def aero_forces_moments(plant: Plant, model: AeroModel, v_body: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Aerodynamic force [N] and moment about the CG [N m] in body axes (paper eq. 3-4).

    Parameters
    ----------
    plant : Plant
    model : AeroModel
    v_body : ndarray, shape (n, 3)
        Air velocity of the aircraft in body axes [m/s].

    Returns
    -------
    force, moment : ndarray, shape (n, 3)
    """
    speed, alpha, beta = flow_angles(v_body)
    if plant.aero is None:
        zero = np.zeros((speed.size, 3))
        return zero, zero.copy()
    c = model.coefficients(alpha, beta)
    qs = 0.5 * plant.rho_kg_m3 * speed**2 * plant.aero.area_m2
    ref = plant.aero
    force = qs[:, None] * c[:, :3]
    moment = qs[:, None] * c[:, 3:] * np.array([ref.span_m, ref.chord_m, ref.span_m])
    return force, moment


@dataclass(frozen=True, repr=False)
class TrimResult(Result):
    """Trim of n air velocities.

    Attributes
    ----------
    v_control : ndarray, shape (n, 3)
        Air velocities in the control frame [m/s].
    phi, theta : ndarray, shape (n,)
        Roll and pitch [rad].
    thrust : ndarray, shape (n,)
        Total hover thrust along body -z [N].
    residual : ndarray, shape (n,)
        Norm of the force balance of equation 10 at the solution [N].
    status : ndarray of str, shape (n,)
        ``"converged"`` (balanced, and the rotors can give the thrust),
        ``"exceeds_limits"`` (balanced, but the thrust lies outside what the
        rotors give with zero net moment: :attr:`limit`, :attr:`limit_ratio`),
        ``"negative_thrust"`` (the balance needs a pull downwards, which rotors
        cannot give) or ``"not_converged"``.
    iterations : ndarray, shape (n,)
    alpha, beta : ndarray, shape (n,)
        Flow angles at the trim [rad].
    aero_force, aero_moment : ndarray, shape (n, 3)
        Aerodynamic force [N] and moment [N m] at the trim, body axes.
    thrust_range : tuple of float
        ``(T_min, T_max)`` [N]: the least and the most total thrust along body
        -z the rotors give with zero net moment, inputs ``u_i = ω_i²`` in
        ``[ω_min², ω_max²]``, at the plant file's tilts
        (:func:`thrust_limits`); NaN, NaN if no input gives zero moment.
    limit : ndarray of str, shape (n,)
        The bound :attr:`limit_ratio` is taken against: ``"n_z_min"`` for a
        thrust below ``T_min``, else ``"n_z_max"``; ``""`` for the
        ``not_converged`` and ``negative_thrust`` points.
    limit_ratio : ndarray, shape (n,)
        Required over available thrust, ``T / T_max`` (or ``T / T_min`` where
        ``limit`` is ``"n_z_min"``) [1]; above 1 (``n_z_max``) or below 1
        (``n_z_min``) the point exceeds the limits.  NaN where ``limit`` is
        ``""``; infinite when no input gives zero moment.
    weight_n : float
        The plant's weight m g [N], the unit of :attr:`n_z`.
    """

    _summary_fields = ("n", "n_converged")

    v_control: np.ndarray
    phi: np.ndarray
    theta: np.ndarray
    thrust: np.ndarray
    residual: np.ndarray
    status: np.ndarray
    iterations: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    aero_force: np.ndarray
    aero_moment: np.ndarray
    thrust_range: tuple[float, float]
    limit: np.ndarray
    limit_ratio: np.ndarray
    weight_n: float

    @property
    def n(self) -> int:
        """Number of air velocities trimmed."""
        return int(self.status.shape[0])

    @property
    def n_converged(self) -> int:
        """Trims with status ``"converged"``."""
        return int(np.count_nonzero(self.converged))

    @property
    def converged(self) -> np.ndarray:
        """Where the force balance was solved with a thrust the rotors point the right way, shape (n,) bool.

        Status ``"converged"`` or ``"exceeds_limits"``: the points the RMS's
        disturbance set is built from (a disturbance exists whether or not
        the rotors can hold it).  :attr:`trimmed` is the stricter test.
        """
        return (self.status == "converged") | (self.status == "exceeds_limits")

    @property
    def trimmed(self) -> np.ndarray:
        """Where the aircraft can be trimmed: balanced and within the rotor limits (status ``"converged"``), shape (n,) bool."""
        return self.status == "converged"

    @property
    def exceeds_limits(self) -> np.ndarray:
        """Where the balance needs a thrust outside the rotors' zero-moment range (status ``"exceeds_limits"``), shape (n,) bool."""
        return self.status == "exceeds_limits"

    @property
    def n_z(self) -> np.ndarray:
        """Required load factor ``T / (m g)`` [1], shape (n,) (infinite or NaN for a weightless plant)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.thrust / self.weight_n

    @property
    def n_z_range(self) -> tuple[float, float]:
        """``(T_min, T_max) / (m g)``: the rotors' zero-moment load-factor range [1]."""
        lo, hi = self.thrust_range
        with np.errstate(divide="ignore", invalid="ignore"):
            return float(np.float64(lo) / self.weight_n), float(np.float64(hi) / self.weight_n)


def thrust_limits(plant: Plant) -> tuple[float, float]:
    """The least and the most total thrust the rotors give with zero net moment [N].

    Two linear programs over the inputs ``u_i = ω_i²`` in ``[ω_min², ω_max²]``
    at the plant file's tilts: minimise and maximise the thrust along body -z,
    ``T(u)`` (row ``n_z`` of
    :func:`~alloc.aircraft.rotors.force_moment_matrix`), subject to zero
    moment about the CG, ``L(u) = M(u) = N(u) = 0``.  In the hover AMS these
    are the two ends of the n_z axis through hover (``n_z = T/(m g)``, zero
    angular acceleration).  When the box's extreme thrust (every rotor at
    ``ω_max``, or at ``ω_min``) already gives zero moment, as for evtol8 and
    quad4, that is the answer, exactly (``T_max = n_rotors · k_T ω_max² ·
    cos(tilt)`` for evtol8); otherwise HiGHS solves the linear program.

    Parameters
    ----------
    plant : Plant

    Returns
    -------
    (float, float)
        ``(T_min, T_max)`` [N]; ``(nan, nan)`` if no input in the box gives
        zero moment.
    """
    from .rotors import force_moment_matrix

    A = force_moment_matrix(plant)  # rows T [N], L, M, N [N m] per unit u
    lo, hi = plant.u_min, plant.u_max
    out = []
    for sense in (-1.0, 1.0):
        # the box's extreme thrust without the moment condition; when it happens to give zero moment
        # (a symmetric layout: evtol8, quad4) it is the answer, exactly, with no LP to solve
        u = np.where(sense * A[0] >= 0, hi, lo)
        if np.all(np.abs(A[1:] @ u) <= 1e-12 * (np.abs(A[1:]) @ np.maximum(np.abs(lo), np.abs(hi)))):
            out.append(float(A[0] @ u))
            continue
        from scipy.optimize import linprog

        size = float(np.max(np.abs(A) * np.maximum(np.abs(lo), np.abs(hi)))) or 1.0  # rows scaled to the set's size
        res = linprog(-sense * A[0] / size, A_eq=A[1:] / size, b_eq=np.zeros(3), bounds=np.column_stack([lo, hi]), method="highs")
        if res.status != 0:
            return math.nan, math.nan
        out.append(float(A[0] @ res.x))
    return out[0], out[1]


def _balance(plant: Plant, model: AeroModel, v_c: np.ndarray, phi: np.ndarray, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x and y residuals of eq. 10 (n, 2) and the closed-form thrust (n,) at (Φ, Θ)."""
    v_b = np.einsum("nij,nj->ni", body_from_control(phi, theta), v_c)
    force, _ = aero_forces_moments(plant, model, v_b)
    grav = plant.weight_n * gravity_body(phi, theta)
    thrust = force[:, 2] + grav[:, 2]
    return force[:, :2] + grav[:, :2], thrust


def trim(
    plant: Plant,
    v_control: object,
    *,
    aero: AeroModel | None = None,
    tol_n: float = 1e-8,
    max_iter: int = 50,
) -> TrimResult:
    """Trim the aircraft in hover-type flight at each air velocity (paper eq. 10), held against the rotor limits.

    Equation 10 is a force balance: it asks the rotors for one thing, the
    total thrust T along body -z.  A balanced point is checked against what
    the rotors can give: T must lie in ``[T_min, T_max]``, the least and most
    total thrust of inputs ``u_i = ω_i²`` in ``[ω_min², ω_max²]`` with zero
    net moment (:func:`thrust_limits`; the hover AMS's n_z axis through hover,
    ``n_z = T/(m g)``).  Zero moment, because a thrust the rotors give only
    together with a moment of their own does not hold the trim attitude.  A
    point outside that range has status ``"exceeds_limits"``, with
    ``limit_ratio = T / T_max`` (or ``T / T_min`` below the range) and
    ``limit`` naming the bound.  With ``ω_min = 0`` the ratio is also the
    factor by which ``ω_max²`` would have to grow for the best zero-moment
    allocation to give T (the set of zero-moment inputs in ``[0, s ω_max²]``
    is s times that in ``[0, ω_max²]``), i.e. the required ``ω²/ω_max²`` of
    the hardest-working rotor; for evtol8 and quad4 every rotor works equally
    hard, so the bound is a channel (n_z), not one rotor.

    The aerodynamic moment at the trim is not part of this test: the rotors
    must cancel it too, but that is the disturbance the RMS analysis checks
    against the AMS (:mod:`alloc.controllability.disturbance`, the points of kind
    ``"trim"``), together with the attitude deviations and the maneuvers.

    Statuses, by precedence: ``"not_converged"`` (residual >= ``tol_n``),
    ``"negative_thrust"`` (T < 0), ``"exceeds_limits"``, ``"converged"``.

    Parameters
    ----------
    plant : Plant
    v_control : array_like, shape (n, 3) or (3,)
        Air velocities ``(u, v, w)`` in the control frame [m/s].
    aero : AeroModel, optional
        Aerodynamic coefficients (default: :func:`default_aero_model`).
    tol_n : float
        Force-balance residual [N] below which a point has converged.
    max_iter : int
        Newton iterations at most.

    Returns
    -------
    TrimResult
        Every point, with its status, its limit and its ratio of required to
        available thrust.
    """
    v = np.asarray(v_control, dtype=float)
    if v.ndim == 1:
        v = v[None, :]
    if v.ndim != 2 or v.shape[1] != 3 or v.shape[0] == 0:
        raise InputError(f"v_control must have shape (n, 3); got {np.shape(v_control)}")
    if not np.all(np.isfinite(v)):
        raise InputError("v_control must be finite")
    if not tol_n > 0 or not max_iter >= 1:
        raise InputError(f"tol_n must be positive and max_iter >= 1; got {tol_n}, {max_iter}")
    model = default_aero_model(plant) if aero is None else aero
    n = v.shape[0]
    x = np.zeros((n, 2))  # (Θ, Φ)
    iterations = np.zeros(n, dtype=int)
    res, _ = _balance(plant, model, v, x[:, 1], x[:, 0])
    norm = np.linalg.norm(res, axis=1)
    active = norm >= tol_n
    for _ in range(max_iter):
        if not np.any(active):
            break
        idx = np.flatnonzero(active)
        xa, va = x[idx], v[idx]
        m = idx.size
        # Central differences in Θ and Φ, all points and perturbations in one evaluation.
        pert = np.array([[FD_STEP, 0.0], [-FD_STEP, 0.0], [0.0, FD_STEP], [0.0, -FD_STEP]])
        xp = (xa[:, None, :] + pert[None, :, :]).reshape(-1, 2)
        rp, _ = _balance(plant, model, np.repeat(va, 4, axis=0), xp[:, 1], xp[:, 0])
        rp = rp.reshape(m, 4, 2)
        J = np.stack([(rp[:, 0] - rp[:, 1]), (rp[:, 2] - rp[:, 3])], axis=2) / (2 * FD_STEP)  # (m, 2, 2)
        try:
            step = -np.linalg.solve(J, res[idx][:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:
            # a singular Newton matrix at some point: the minimum-norm step of each point's own 2 x 2 system
            step = -np.einsum("nij,nj->ni", np.linalg.pinv(J), res[idx])
        # Damped: halve the step until the residual drops (at most 12 halvings).
        scale = np.ones(m)
        base = norm[idx]
        new_x, new_res, new_norm = xa.copy(), res[idx].copy(), base.copy()
        pending = np.ones(m, dtype=bool)
        for _ in range(13):
            if not np.any(pending):
                break
            p = np.flatnonzero(pending)
            trial = xa[p] + scale[p, None] * step[p]
            r_trial, _ = _balance(plant, model, va[p], trial[:, 1], trial[:, 0])
            n_trial = np.linalg.norm(r_trial, axis=1)
            better = n_trial < base[p]
            accept = p[better]
            new_x[accept], new_res[accept], new_norm[accept] = trial[better], r_trial[better], n_trial[better]
            pending[accept] = False
            scale[p[~better]] *= 0.5
        stalled = pending  # no decrease found: stop iterating these points
        x[idx], res[idx], norm[idx] = new_x, new_res, new_norm
        iterations[idx] += 1
        active[idx] = (new_norm >= tol_n) & ~stalled
    theta, phi = x[:, 0], x[:, 1]
    _, thrust = _balance(plant, model, v, phi, theta)
    v_b = np.einsum("nij,nj->ni", body_from_control(phi, theta), v)
    force, moment = aero_forces_moments(plant, model, v_b)
    _, alpha, beta = flow_angles(v_b)
    status = np.where(norm < tol_n, "converged", "not_converged").astype(object)
    status[(status == "converged") & (thrust < 0)] = "negative_thrust"
    t_min, t_max = thrust_limits(plant)
    held = status == "converged"
    above = held & ~(thrust <= t_max)  # NaN limits (no zero-moment input): every point is above
    below = held & ~above & (thrust < t_min)
    limit = np.where(held, np.where(below, "n_z_min", "n_z_max"), "").astype(object)
    ratio = np.full(n, np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio[held] = thrust[held] / t_max if t_max > 0 else np.where(above[held], np.inf, 0.0)
        ratio[below] = thrust[below] / t_min
    status[above | below] = "exceeds_limits"
    return TrimResult(v, phi, theta, thrust, norm, status.astype(str), iterations, alpha, beta, force, moment,
                      (t_min, t_max), limit.astype(str), ratio, float(plant.weight_n))

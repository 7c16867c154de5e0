"""Hover trim over an airspeed envelope (Söpper et al. 2021, equation 10).

For an air velocity ``V_C`` in the control frame, find pitch Θ, roll Φ and the
total hover thrust T (along body -z) such that

    F_A(Θ, Φ, V_C) + (0, 0, -T) + m g (-sin Θ, cos Θ sin Φ, cos Θ cos Φ) = 0.

The z equation gives T in closed form; Θ and Φ are found by a damped Newton
iteration on the x and y equations, vectorised over all points, with a
central-difference Jacobian.  Every point reports its residual [N] and status;
none is dropped.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ..errors import InputError
from .frames import body_from_control, flow_angles, gravity_body
from .plant import Plant

__all__ = ["AeroModel", "NoAero", "TrimResult", "aero_forces_moments", "trim", "default_aero_model"]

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


@dataclass(frozen=True)
class TrimResult:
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
        ``"converged"``, ``"not_converged"`` or ``"negative_thrust"`` (the
        balance needs a pull downwards, which rotors cannot give).
    iterations : ndarray, shape (n,)
    alpha, beta : ndarray, shape (n,)
        Flow angles at the trim [rad].
    aero_force, aero_moment : ndarray, shape (n, 3)
        Aerodynamic force [N] and moment [N m] at the trim, body axes.
    """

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

    @property
    def converged(self) -> np.ndarray:
        return self.status == "converged"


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
    """Trim the aircraft in hover-type flight at each air velocity (paper eq. 10).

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
    status = np.where(norm < tol_n, "converged", "not_converged")
    status = np.where((status == "converged") & (thrust < 0), "negative_thrust", status)
    return TrimResult(v, phi, theta, thrust, norm, status, iterations, alpha, beta, force, moment)

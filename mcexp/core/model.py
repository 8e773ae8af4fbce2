"""Quasi-static model of a planar rigid body held by impedance springs.

Notation (the paper's Sections II and IV):

- ``z = (x, y, θ)``: the pose of the held body (frame P), shape ``(..., 3)``.
- ``points``: the body-frame contact points ``ᴾc_i``, shape ``(N, 2)`` (or broadcastable
  ``(..., N, 2)``).  For the dual-arm peg they are ``(∓r, 0)`` (Eq. arm2center).
- ``u``: the controls, one 2-D spring anchor per contact, shape ``(..., N, 2)``.
- ``k``: the spring stiffness: a scalar, one scalar per contact ``(N,)``, or symmetric
  ``(N, 2, 2)`` matrices ``K_i`` (Eq. E_i).

The potential is ``W(z, u) = Σ_i ½ ‖u_i − c_i(z)‖²_{K_i}`` (Eq. W with Eq. E_i); equilibria
solve ``∂zW = 0`` (Eq. W_z) and are stable where ``∂zzW`` is positive definite; the paper's
sufficient test is ``det ∂zzW > 0`` (Eq. ineq constraint).

Everything is batched: leading dimensions of ``z`` and ``u`` broadcast against each other.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "EquilibriumNotConverged",
    "contact_jacobian",
    "contact_normals",
    "contact_points",
    "dual_arm_equilibrium",
    "dual_arm_normals",
    "dual_arm_points",
    "grad_z",
    "hessian_zz",
    "is_stable",
    "potential",
    "rotation",
    "solve_equilibrium",
]


class EquilibriumNotConverged(RuntimeError):
    """Raised by :func:`solve_equilibrium` when Newton's method does not converge."""


def rotation(theta: np.ndarray) -> np.ndarray:
    """``R(θ)``, shape ``(..., 2, 2)`` for ``theta`` of shape ``(...)``."""
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def dual_arm_points(r: float) -> np.ndarray:
    """Body-frame contact points ``(−r, 0)`` and ``(r, 0)`` of the dual-arm grasp (Eq. arm2center).

    ``r`` is the half width of the grasped part plus the pad thickness.
    """
    if not r > 0:
        raise ValueError(f"r must be positive (half width of the grasp), got {r!r}")
    return np.array([[-r, 0.0], [r, 0.0]])


def dual_arm_normals() -> np.ndarray:
    """Body-frame outward surface normals ``(∓1, 0)`` at the two dual-arm contacts."""
    return np.array([[-1.0, 0.0], [1.0, 0.0]])


def _rotate(z: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """``R(θ) v`` for body-frame vectors ``(..., N, 2)``, written out (no 2x2 matrix products)."""
    theta = np.asarray(z, dtype=float)[..., 2, None]
    cos, sin = np.cos(theta), np.sin(theta)
    v = np.asarray(vectors, dtype=float)
    vx, vy = v[..., 0], v[..., 1]
    return np.stack([cos * vx - sin * vy, sin * vx + cos * vy], axis=-1)


def contact_points(z: np.ndarray, points: np.ndarray) -> np.ndarray:
    """World contact points ``c_i(z) = p + R(θ) ᴾc_i`` (Eq. arm2center), shape ``(..., N, 2)``."""
    z = np.asarray(z, dtype=float)
    return z[..., None, :2] + _rotate(z, points)


def contact_normals(z: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """World outward unit normals ``n_i(z) = R(θ) ᴾn_i``, shape ``(..., N, 2)``."""
    return _rotate(z, normals)


def _perp(a: np.ndarray) -> np.ndarray:
    """``J a = a^⊥``: ``a`` turned by +90°."""
    return np.stack([-a[..., 1], a[..., 0]], axis=-1)


def contact_jacobian(z: np.ndarray, points: np.ndarray) -> np.ndarray:
    """``∂c_i/∂z = [I₂ | J R(θ) ᴾc_i]``, shape ``(..., N, 2, 3)``."""
    lever = _rotate(z, points)  # R(θ) ᴾc_i
    eye = np.broadcast_to(np.eye(2), (*lever.shape[:-1], 2, 2))
    return np.concatenate([eye, _perp(lever)[..., None]], axis=-1)


def _stiffness(k, n_contacts: int) -> np.ndarray:
    """Stiffness as ``(N, 2, 2)`` matrices from a scalar, ``(N,)`` scalars or ``(N, 2, 2)``."""
    k = np.asarray(k, dtype=float)
    if k.ndim == 0:
        k = np.full(n_contacts, float(k))
    if k.shape == (n_contacts,):
        return k[:, None, None] * np.eye(2)
    if k.shape != (n_contacts, 2, 2):
        raise ValueError(
            f"k must be a scalar, shape ({n_contacts},) or ({n_contacts}, 2, 2); got {k.shape}"
        )
    if not np.allclose(k, np.swapaxes(k, -1, -2)):
        raise ValueError("k must hold symmetric 2x2 stiffness matrices (Eq. E_i)")
    return k


def _apply(stiff: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``K_i v_i`` for ``stiff (N, 2, 2)`` and ``v (..., N, 2)``, written out."""
    vx, vy = v[..., 0], v[..., 1]
    return np.stack(
        [stiff[:, 0, 0] * vx + stiff[:, 0, 1] * vy, stiff[:, 1, 0] * vx + stiff[:, 1, 1] * vy],
        axis=-1,
    )


def _spring_forces(z, u, points, k):
    """Levers ``R(θ) ᴾc_i``, stiffness ``K``, displacements ``u_i − c_i`` and forces
    ``f_i = K_i (u_i − c_i)`` (Eq. f_i)."""
    points = np.asarray(points, dtype=float)
    z = np.asarray(z, dtype=float)
    lever = _rotate(z, points)
    stiff = _stiffness(k, points.shape[-2])
    e = np.asarray(u, dtype=float) - (z[..., None, :2] + lever)
    return lever, stiff, e, _apply(stiff, e)


def potential(z: np.ndarray, u: np.ndarray, points: np.ndarray, k) -> np.ndarray:
    """``W(z, u) = Σ_i ½ (u_i − c_i)ᵀ K_i (u_i − c_i)`` (Eq. W, Eq. E_i), shape ``(...)``."""
    _, _, e, f = _spring_forces(z, u, points, k)
    return 0.5 * np.sum(e * f, axis=(-1, -2))


def grad_z(z: np.ndarray, u: np.ndarray, points: np.ndarray, k) -> np.ndarray:
    """``∂zW = −Σ_i (∂c_i/∂z)ᵀ f_i``, shape ``(..., 3)`` (Eq. W_z for N contacts).

    For the dual-arm layout with ``K_i = k_c I`` this is the paper's Eq. W_z:
    ``(k_c(2x − u1x − u2x), k_c(2y − u1y − u2y), (k_c/2)(u1 − u2)·(c1 − c2)^⊥)``, where
    ``a^⊥ = R(−π/2) a = (a_y, −a_x)``.
    """
    lever, _, _, f = _spring_forces(z, u, points, k)
    torque = np.sum(f * _perp(lever), axis=(-1, -2))
    return -np.concatenate([np.sum(f, axis=-2), torque[..., None]], axis=-1)


def hessian_zz(z: np.ndarray, u: np.ndarray, points: np.ndarray, k) -> np.ndarray:
    """Analytic ``∂zzW``, shape ``(..., 3, 3)``, at any ``(z, u)``, not only at equilibrium.

    With levers ``l_i = R(θ) ᴾc_i`` and ``∂c_i/∂z = [I | l_i^⊥]``:
    ``∂ppW = Σ K_i``, ``∂pθW = Σ K_i l_i^⊥`` and
    ``∂θθW = Σ l_i^⊥ᵀ K_i l_i^⊥ + Σ f_i · l_i`` (the last term from ``∂²c_i/∂θ² = −l_i``).
    For the dual-arm layout it reduces to Eq. Hessian,
    ``diag(2k_c, 2k_c, (k_c/2)(u1 − u2)·(c1 − c2))``.
    """
    lever, stiff, _, f = _spring_forces(z, u, points, k)
    lperp = _perp(lever)
    k_lperp = _apply(stiff, lperp)
    cross = np.sum(k_lperp, axis=-2)  # (..., 2)
    h_tt = np.sum(lperp * k_lperp, axis=(-1, -2)) + np.sum(f * lever, axis=(-1, -2))
    hess = np.empty((*h_tt.shape, 3, 3))
    hess[..., :2, :2] = np.sum(stiff, axis=0)
    hess[..., :2, 2] = cross
    hess[..., 2, :2] = cross
    hess[..., 2, 2] = h_tt
    return hess


def dual_arm_equilibrium(u: np.ndarray, m: int = 0) -> np.ndarray:
    """Closed-form dual-arm equilibrium of Section IV-B, shape ``(..., 3)``.

    ``x* = (u1x + u2x)/2``, ``y* = (u1y + u2y)/2``, ``θ* = atan2(u2y − u1y, u2x − u1x) + mπ``.
    Even ``m`` aligns ``c2 − c1`` with ``u2 − u1`` (stable); odd ``m`` anti-aligns them (the
    controls cross over the body: unstable).  Valid for equal isotropic stiffness and contact
    points ``(∓r, 0)``; ``u`` has shape ``(..., 2, 2)``.
    """
    u = np.asarray(u, dtype=float)
    if u.shape[-2:] != (2, 2):
        raise ValueError(f"u must have shape (..., 2, 2) for the dual-arm grasp, got {u.shape}")
    mid = 0.5 * (u[..., 0, :] + u[..., 1, :])
    d = u[..., 1, :] - u[..., 0, :]
    theta = np.arctan2(d[..., 1], d[..., 0]) + m * np.pi
    return np.concatenate([mid, theta[..., None]], axis=-1)


def solve_equilibrium(
    u: np.ndarray,
    points: np.ndarray,
    k,
    z0: np.ndarray,
    *,
    tol: float = 1e-10,
    max_iter: int = 100,
    max_rotation_step: float = 0.5,
) -> np.ndarray:
    """Equilibrium ``z*`` with ``∂zW(z*, u) = 0`` (Eq. W_z) by Newton's method from ``z0``.

    Works for any number of contacts.  Each step solves ``∂zzW Δz = −∂zW``; the rotation part
    of a step is limited to ``max_rotation_step`` rad so that iterates far from an equilibrium
    do not jump between branches.  Newton converges to the stationary point nearest to
    ``z0``, stable or not: check the result with :func:`is_stable`.  Converged means every
    component of the last step is below ``tol`` (in m and rad).

    Raises :class:`EquilibriumNotConverged` naming the worst residual when ``max_iter`` steps
    do not converge or ``∂zzW`` is singular along the way.
    """
    z = np.array(
        np.broadcast_to(z0, np.broadcast_shapes(np.shape(z0), np.shape(u)[:-2] + (3,))), dtype=float
    )
    for _ in range(max_iter):
        g = grad_z(z, u, points, k)
        h = hessian_zz(z, u, points, k)
        try:
            step = -np.linalg.solve(h, g[..., None])[..., 0]
        except np.linalg.LinAlgError as err:
            raise EquilibriumNotConverged(
                "solve_equilibrium: ∂zzW is singular; the controls do not fix the pose "
                "(for example coincident controls); start elsewhere or change u"
            ) from err
        limit = np.minimum(1.0, max_rotation_step / np.maximum(np.abs(step[..., 2]), 1e-300))
        step = step * limit[..., None]
        z = z + step
        if np.all(np.abs(step) <= tol) and np.all(np.isfinite(z)):
            return z
    residual = float(np.max(np.abs(grad_z(z, u, points, k))))
    raise EquilibriumNotConverged(
        f"solve_equilibrium: no convergence in {max_iter} Newton steps "
        f"(largest |∂zW| = {residual:.3g}); raise max_iter or start closer to an equilibrium"
    )


def is_stable(hess: np.ndarray, criterion: str = "positive_definite") -> np.ndarray:
    """Stability of an equilibrium from ``H = ∂zzW``, shape ``(...)`` of bools.

    ``criterion="positive_definite"``: all eigenvalues of ``H`` positive, the stability
    condition itself.  ``criterion="det"``: the paper's test ``det H > 0`` (Eq. ineq
    constraint).  For the dual-arm grasp both agree, since the translational block of Eq.
    Hessian is ``2k_c I ≻ 0``; in general ``det H > 0`` also holds with two negative
    eigenvalues, so prefer the default.
    """
    hess = np.asarray(hess, dtype=float)
    if criterion == "positive_definite":
        sym = 0.5 * (hess + np.swapaxes(hess, -1, -2))
        return np.linalg.eigvalsh(sym)[..., 0] > 0
    if criterion == "det":
        return np.linalg.det(hess) > 0
    raise ValueError(f"criterion must be 'positive_definite' or 'det', got {criterion!r}")

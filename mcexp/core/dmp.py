"""Dynamic Movement Primitives for the control trajectories (Section II-D of the paper).

Notation: ``K`` control dimensions (``u ∈ R^K``; 4 for two planar pads), ``P`` basis functions
per dimension, weights ``Θ ∈ R^{K×P}``, duration ``T``, samples every ``dt``; ``t_k = k·dt`` for
``k = 0 … T/dt``.  Each dimension follows the transformation system (Ijspeert et al. 2013)

    τ² ÿ = α β (g(t) − y) − α τ ẏ + α β f(t),       y(0) = u0, ẏ(0) = 0,

with ``τ = T``, critical damping ``β = α/4``, a *delayed goal* ``g(t) = u0 + (uT − u0) w(t/T)``
that moves from ``u0`` to ``uT`` along the quintic sigmoid ``w(x) = 10x³ − 15x⁴ + 6x⁵``, and
the forcing term ``f(t) = Σ_j ψ_j(t) θ_j / Σ_j ψ_j(t)`` (normalised Gaussians evenly spaced in
time; the canonical phase of a fixed-duration DMP is a monotone function of time, so the basis
is written in time directly).  ``f`` is scaled by ``α β`` like the goal, so a weight has the
units of the control: a constant forcing ``θ`` moves the spring's equilibrium by ``θ``.

A classical DMP only reaches its goal asymptotically.  The paper needs ``u(0) = u0`` and
``u(T) = uT`` exactly (the DMP map of Section II-D), so the rollout adds the endpoint
correction ``(uT − y(T)) w(t/T)``, which vanishes with its slope at ``t = 0``:

    u(t) = y(t) + (uT − y(T)) w(t/T).

The system is linear, so ``u(t) = (1 − φ(t)) u0 + φ(t) uT + Σ_j θ_j M_j(t)`` with a goal
profile ``φ`` (``φ(0) = 0``, ``φ(T) = 1``, monotone: no overshoot for ``Θ = 0``) and weight
modes ``M_j`` (``M_j(0) = M_j(T) = 0``).  Both are integrated once at construction; a rollout
of any batch of ``Θ`` is then one matrix product, with the boundary values exact.  Nothing
divides by ``uT − u0``: a dimension with ``u0 = uT`` is shaped by ``Θ`` alone.

References: A. J. Ijspeert, J. Nakanishi, H. Hoffmann, P. Pastor, S. Schaal, "Dynamical
movement primitives: learning attractor models for motor behaviors", Neural Computation 2013.
"""

from __future__ import annotations

import math

import numpy as np

from mcexp.core.errors import ParamError

__all__ = ["DMP"]


def _quintic(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The sigmoid ``w(x) = 10x³ − 15x⁴ + 6x⁵`` on ``[0, 1]`` and its derivative ``dw/dx``."""
    return x**3 * (10 - 15 * x + 6 * x**2), 30 * x**2 * (1 - x) ** 2


class DMP:
    """A ``K``-dimensional DMP with ``P`` basis functions per dimension, batched over ``Θ``.

    Args:
        n_dims: ``K``, the number of control dimensions.
        n_basis: ``P``, the number of basis functions per dimension.
        duration: ``T`` in seconds.
        dt: sample period in seconds; ``duration`` must be a whole multiple of it.
        alpha: spring gain ``α`` of the transformation system (``β = α/4``).
        width: basis width as a multiple of the spacing between basis centres.

    A bad argument raises :class:`~mcexp.core.errors.ParamError` naming it.
    """

    def __init__(
        self,
        n_dims: int,
        n_basis: int,
        duration: float,
        dt: float,
        *,
        alpha: float = 25.0,
        width: float = 0.75,
    ):
        if not (isinstance(n_dims, int | np.integer) and n_dims >= 1):
            raise ParamError("n_dims", n_dims, "an integer >= 1")
        if not (isinstance(n_basis, int | np.integer) and n_basis >= 1):
            raise ParamError("n_basis", n_basis, "an integer >= 1")
        if not duration > 0:
            raise ParamError("duration", duration, "> 0 seconds")
        if not dt > 0:
            raise ParamError("dt", dt, "> 0 seconds")
        steps = duration / dt
        if abs(steps - round(steps)) > 1e-9 * max(1.0, steps):
            raise ParamError("duration", duration, f"a whole multiple of dt ({dt})")
        for name, value in (("alpha", alpha), ("width", width)):
            if not value > 0:
                raise ParamError(name, value, "> 0")
        self.n_dims, self.n_basis = int(n_dims), int(n_basis)
        self.duration, self.dt = float(duration), float(dt)
        self.alpha, self.width = float(alpha), float(width)
        self.times = np.arange(round(steps) + 1) * self.dt
        self.times[-1] = self.duration
        self._phi, self._dphi, self._modes, self._dmodes = self._integrate()

    @property
    def n_steps(self) -> int:
        """Number of samples, ``T/dt + 1`` (both ends included)."""
        return self.times.size

    @property
    def shape(self) -> tuple[int, int]:
        """Shape ``(K, P)`` of one weight matrix ``Θ``."""
        return self.n_dims, self.n_basis

    @property
    def n_weights(self) -> int:
        """``K·P``: the length of the flat parameter vector an optimiser sees."""
        return self.n_dims * self.n_basis

    def mode_peaks(self) -> np.ndarray:
        """``max_t |M_j(t)|`` per basis ``(P,)``: how far (in the control's unit) a unit weight
        ``θ_j`` moves the control at most.  Dividing an exploration in control units by it
        gives each weight the standard deviation that moves the controls by that much."""
        return np.abs(self._modes).max(axis=0)

    def basis(self, t: np.ndarray) -> np.ndarray:
        """Normalised basis ``ψ_j(t)/Σ_i ψ_i(t)``, shape ``(len(t), P)``; rows sum to 1."""
        x = np.asarray(t, dtype=float)[:, None] / self.duration
        if self.n_basis == 1:
            return np.ones_like(x)
        centres = np.linspace(0.0, 1.0, self.n_basis)
        sigma = self.width * (centres[1] - centres[0])
        log_psi = -0.5 * ((x - centres) / sigma) ** 2
        psi = np.exp(log_psi - log_psi.max(axis=1, keepdims=True))
        return psi / psi.sum(axis=1, keepdims=True)

    def _integrate(self):
        """Goal profile ``φ``, weight modes ``M`` and their time derivatives on ``times``.

        Column 0 answers a unit goal step (``u0 = 0``, ``uT = 1``, ``Θ = 0``); column ``j + 1``
        answers ``θ_j = 1`` with ``u0 = uT = 0``.  Classical RK4 with sub-steps keeps
        ``ω h <= 0.05`` (``ω = α/(2τ)``), far below its stability limit.
        """
        tau, omega2 = self.duration, self.alpha**2 / (4 * self.duration**2)
        n_sub = max(1, math.ceil(self.alpha / (2 * tau) * self.dt / 0.05))
        h = self.dt / n_sub
        t_half = np.arange(2 * n_sub * (self.n_steps - 1) + 1) * (h / 2)
        goal, _ = _quintic(np.clip(t_half / tau, 0.0, 1.0))
        drive = omega2 * np.concatenate([goal[:, None], self.basis(t_half)], axis=1)

        def deriv(state, b):
            y, v = state
            return np.stack([v, b - omega2 * y - (self.alpha / tau) * v])

        state = np.zeros((2, self.n_basis + 1))
        out = np.empty((self.n_steps, 2, self.n_basis + 1))
        out[0] = state
        for i in range(1, self.n_steps):
            for s in range(n_sub):
                m = 2 * (n_sub * (i - 1) + s)
                k1 = deriv(state, drive[m])
                k2 = deriv(state + 0.5 * h * k1, drive[m + 1])
                k3 = deriv(state + 0.5 * h * k2, drive[m + 1])
                k4 = deriv(state + h * k3, drive[m + 2])
                state = state + (h / 6) * (k1 + 2 * k2 + 2 * k3 + k4)
            out[i] = state
        y, v = out[:, 0], out[:, 1]
        w, dw = _quintic(self.times / tau)
        dw = dw / tau
        phi = y[:, 0] + (1.0 - y[-1, 0]) * w
        dphi = v[:, 0] + (1.0 - y[-1, 0]) * dw
        modes = y[:, 1:] - y[-1, 1:] * w[:, None]
        dmodes = v[:, 1:] - y[-1, 1:] * dw[:, None]
        phi[0], phi[-1] = 0.0, 1.0
        modes[0], modes[-1] = 0.0, 0.0
        return phi, dphi, modes, dmodes

    def _check(self, theta, u0, uT):
        theta = np.asarray(theta, dtype=float)
        if theta.shape[-2:] != self.shape:
            raise ValueError(
                f"theta must have shape (..., {self.n_dims}, {self.n_basis}), got {theta.shape}"
            )
        u0, uT = np.asarray(u0, dtype=float), np.asarray(uT, dtype=float)
        for name, val in (("u0", u0), ("uT", uT)):
            if val.shape[-1:] != (self.n_dims,):
                raise ValueError(f"{name} must have shape (..., {self.n_dims}), got {val.shape}")
        return theta, u0, uT

    def rollout(self, theta: np.ndarray, u0: np.ndarray, uT: np.ndarray) -> np.ndarray:
        """Controls ``u(t)`` on :attr:`times`, shape ``(..., n_steps, K)``.

        ``theta (..., K, P)``, ``u0 (..., K)`` and ``uT (..., K)`` broadcast over their leading
        dimensions.  ``u[..., 0, :] == u0`` and ``u[..., -1, :] == uT`` for every ``Θ``.
        """
        theta, u0, uT = self._check(theta, u0, uT)
        phi = self._phi[:, None]
        shaped = np.einsum("...kp,tp->...tk", theta, self._modes)
        return (1.0 - phi) * u0[..., None, :] + phi * uT[..., None, :] + shaped

    def velocity(self, theta: np.ndarray, u0: np.ndarray, uT: np.ndarray) -> np.ndarray:
        """Control velocities ``du/dt`` on :attr:`times`, shape ``(..., n_steps, K)``.

        Continuous for any ``Θ`` and zero at ``t = 0`` (the motion starts from rest).
        """
        theta, u0, uT = self._check(theta, u0, uT)
        shaped = np.einsum("...kp,tp->...tk", theta, self._dmodes)
        return self._dphi[:, None] * (uT - u0)[..., None, :] + shaped

    def fit(self, u: np.ndarray, u0: np.ndarray, uT: np.ndarray) -> np.ndarray:
        """The weights ``Θ (K, P)`` whose rollout from ``u0`` to ``uT`` is nearest to the
        trajectory ``u (n_steps, K)`` on :attr:`times` in least squares (imitation of a
        demonstration, Ijspeert et al. 2013, Section 2.1, in the linear form of this class's
        rollout): ``u − (1 − φ) u0 − φ uT`` projected onto the weight modes ``M_j``, one
        control dimension at a time.  A rollout of this DMP is fitted exactly: ``fit``
        returns its ``Θ``; any other ``u`` leaves a residual orthogonal to every mode."""
        u = np.asarray(u, dtype=float)
        if u.shape != (self.n_steps, self.n_dims):
            raise ValueError(
                f"u must have shape ({self.n_steps}, {self.n_dims}) (times x controls), "
                f"got {u.shape}"
            )
        if not np.all(np.isfinite(u)):
            raise ValueError("u must be finite")
        zero = np.zeros(self.shape)
        residual = u - self.rollout(zero, u0, uT)
        theta, *_ = np.linalg.lstsq(self._modes, residual, rcond=None)
        return theta.T

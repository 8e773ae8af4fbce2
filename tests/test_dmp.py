"""DMP rollouts: exact boundaries, no overshoot, smoothness, and a slow ODE reference."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy.integrate import solve_ivp

from mcexp.core.dmp import DMP


@pytest.fixture(scope="module")
def dmp():
    return DMP(4, 8, duration=1.5, dt=0.005)


def test_times_and_shapes(dmp):
    assert dmp.n_steps == 301 and dmp.times[0] == 0 and dmp.times[-1] == 1.5
    assert dmp.shape == (4, 8) and dmp.n_weights == 32
    u = dmp.rollout(np.zeros((3, 5, 4, 8)), np.zeros(4), np.ones(4))
    assert u.shape == (3, 5, 301, 4)
    np.testing.assert_allclose(dmp.basis(dmp.times).sum(axis=1), 1.0)


@settings(max_examples=60, deadline=None)
@given(
    theta=hnp.arrays(np.float64, (4, 8), elements=st.floats(-1e3, 1e3)),
    u0=hnp.arrays(np.float64, (4,), elements=st.floats(-10, 10)),
    uT=hnp.arrays(np.float64, (4,), elements=st.floats(-10, 10)),
)
def test_boundaries_are_exact_for_any_theta(dmp, theta, u0, uT):
    u = dmp.rollout(theta, u0, uT)
    assert np.max(np.abs(u[0] - u0)) <= 1e-12
    assert np.max(np.abs(u[-1] - uT)) <= 1e-12


def test_zero_weights_give_a_monotone_path_without_overshoot(dmp):
    u0, uT = np.array([0.0, 1.0, -0.3, 0.2]), np.array([0.5, -1.0, -0.3, 0.25])
    u = dmp.rollout(np.zeros((4, 8)), u0, uT)
    step = np.diff(u, axis=0) * np.sign(uT - u0)
    assert np.all(step >= -1e-15)
    lo, hi = np.minimum(u0, uT), np.maximum(u0, uT)
    assert np.all((u >= lo - 1e-15) & (u <= hi + 1e-15))
    np.testing.assert_allclose(u[:, 2], -0.3, rtol=0, atol=1e-15)  # u0 == uT stays put


def test_equal_endpoints_are_shaped_by_theta_alone(dmp, rng):
    theta = rng.normal(scale=0.05, size=(4, 8))
    u = dmp.rollout(theta, np.full(4, 0.2), np.full(4, 0.2))
    assert np.all(np.ptp(u, axis=0) > 1e-3)
    np.testing.assert_allclose(u[[0, -1]], 0.2, atol=1e-15)


def test_batched_rollout_equals_one_at_a_time(dmp, rng):
    theta = rng.normal(size=(6, 4, 8))
    u0, uT = rng.normal(size=(6, 4)), rng.normal(size=4)
    batched = dmp.rollout(theta, u0, uT)
    for r in range(6):
        np.testing.assert_allclose(batched[r], dmp.rollout(theta[r], u0[r], uT), atol=1e-14)


def test_velocity_is_the_derivative_and_continuous(dmp, rng):
    theta = rng.normal(scale=0.2, size=(4, 8))
    u0, uT = rng.normal(size=4), rng.normal(size=4)
    u = dmp.rollout(theta, u0, uT)
    v = dmp.velocity(theta, u0, uT)
    central = (u[2:] - u[:-2]) / (2 * dmp.dt)
    np.testing.assert_allclose(v[1:-1], central, atol=1e-3 * np.abs(v).max())
    np.testing.assert_allclose(v[0], 0.0, atol=1e-12)


def test_velocity_has_no_jumps(rng):
    """Continuous velocity: its largest change between samples halves when dt halves."""
    theta = rng.normal(scale=0.5, size=(3, 10))
    u0, uT = rng.normal(size=3), rng.normal(size=3)
    jumps = [
        np.abs(np.diff(DMP(3, 10, 1.0, dt).velocity(theta, u0, uT), axis=0)).max()
        for dt in (0.01, 0.005)
    ]
    assert jumps[1] == pytest.approx(jumps[0] / 2, rel=0.1)


def test_rollout_matches_a_direct_ode_integration(rng):
    """Slow twin: integrate the transformation system for one Θ with scipy, then correct."""
    T, dt, alpha = 2.0, 0.01, 25.0
    dmp = DMP(2, 6, T, dt, alpha=alpha)
    theta = rng.normal(scale=0.1, size=(2, 6))
    u0, uT = np.array([0.1, -0.2]), np.array([0.4, -0.2])
    beta, tau = alpha / 4, T

    def w(t):
        x = np.clip(t / T, 0, 1)
        return 10 * x**3 - 15 * x**4 + 6 * x**5

    def rhs(t, s):
        y, v = s[:2], s[2:]
        g = u0 + (uT - u0) * w(t)
        f = theta @ dmp.basis(np.array([t]))[0]
        return np.concatenate(
            [v, (alpha * beta * (g - y) - alpha * tau * v + alpha * beta * f) / tau**2]
        )

    sol = solve_ivp(
        rhs,
        (0, T),
        np.concatenate([u0, np.zeros(2)]),
        t_eval=dmp.times,
        rtol=1e-11,
        atol=1e-13,
        method="DOP853",
    )
    y = sol.y[:2].T
    expected = y + (uT - y[-1]) * w(dmp.times)[:, None]
    np.testing.assert_allclose(dmp.rollout(theta, u0, uT), expected, atol=1e-7)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"n_dims": 0}, "n_dims=0: must be an integer >= 1"),
        ({"n_basis": 0}, "n_basis=0: must be an integer >= 1"),
        ({"duration": 0.0}, "duration=0.0: must be > 0"),
        ({"dt": -0.1}, "dt=-0.1: must be > 0"),
        ({"dt": 0.3}, "duration=1.0: must be a whole multiple of dt"),
    ],
)
def test_bad_settings_are_rejected(kwargs, message):
    args = {"n_dims": 2, "n_basis": 3, "duration": 1.0, "dt": 0.01, **kwargs}
    with pytest.raises(ValueError, match=message):
        DMP(**args)


def test_bad_shapes_are_rejected(dmp):
    with pytest.raises(ValueError, match=r"theta must have shape \(\.\.\., 4, 8\)"):
        dmp.rollout(np.zeros((4, 7)), np.zeros(4), np.zeros(4))
    with pytest.raises(ValueError, match=r"uT must have shape \(\.\.\., 4\)"):
        dmp.rollout(np.zeros((4, 8)), np.zeros(4), np.zeros(3))


def test_fit_recovers_the_weights_of_a_rollout(dmp, rng):
    theta = rng.normal(size=dmp.shape)
    u0, uT = rng.normal(size=4), rng.normal(size=4)
    assert dmp.fit(dmp.rollout(theta, u0, uT), u0, uT) == pytest.approx(theta, abs=1e-9)


def test_fit_leaves_a_residual_orthogonal_to_every_weight_mode(dmp, rng):
    """Least squares against the normal equations: perturbing any one weight of the fit
    makes its rollout farther from the trajectory (a brute-force check of optimality)."""
    u0, uT = rng.normal(size=4), rng.normal(size=4)
    t = dmp.times / dmp.duration
    u = np.stack([np.sin(2 * np.pi * 3 * t + k) for k in range(4)], axis=1)  # off the span
    theta = dmp.fit(u, u0, uT)
    gap = np.sum((dmp.rollout(theta, u0, uT) - u) ** 2)
    assert gap > 1e-3  # u is not a rollout: the check is not the exact case above
    for k, j in np.ndindex(*dmp.shape):
        for step in (1e-3, -1e-3):
            nudged = theta.copy()
            nudged[k, j] += step
            assert np.sum((dmp.rollout(nudged, u0, uT) - u) ** 2) > gap


def test_fit_refuses_a_trajectory_of_the_wrong_shape_or_not_finite(dmp):
    u = np.zeros((dmp.n_steps, 4))
    with pytest.raises(ValueError, match=r"u must have shape \(\d+, 4\)"):
        dmp.fit(u[:-1], np.zeros(4), np.zeros(4))
    u[3, 1] = np.nan
    with pytest.raises(ValueError, match="u must be finite"):
        dmp.fit(u, np.zeros(4), np.zeros(4))

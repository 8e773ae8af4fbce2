"""The quasi-static model against finite differences and the paper's dual-arm closed forms."""

import numpy as np
import pytest
from conftest import random_layout

from mcexp.core import model

KINDS = ["scalar", "per_contact", "matrix"]


def fd_grad(fun, z, h=1e-6):
    """Central finite differences of a scalar function of z (..., 3)."""
    out = np.zeros(z.shape)
    for i in range(3):
        dz = np.zeros(3)
        dz[i] = h
        out[..., i] = (fun(z + dz) - fun(z - dz)) / (2 * h)
    return out


def fd_hess(fun, z, h=1e-4):
    """Second-order central differences of a scalar function of z (..., 3)."""
    out = np.zeros((*z.shape, 3))
    for i in range(3):
        for j in range(3):
            ei, ej = np.eye(3)[i] * h, np.eye(3)[j] * h
            out[..., i, j] = (
                fun(z + ei + ej) - fun(z + ei - ej) - fun(z - ei + ej) + fun(z - ei - ej)
            ) / (4 * h * h)
    return out


def random_state(rng, batch, n_contacts):
    z = np.concatenate(
        [rng.uniform(-0.1, 0.1, (*batch, 2)), rng.uniform(-np.pi, np.pi, (*batch, 1))], axis=-1
    )
    u = rng.uniform(-0.15, 0.15, (*batch, n_contacts, 2))
    return z, u


@pytest.mark.parametrize("n_contacts", [2, 3, 4])
@pytest.mark.parametrize("kind", KINDS)
def test_gradient_matches_finite_differences(rng, n_contacts, kind):
    points, k = random_layout(rng, n_contacts, kind)
    z, u = random_state(rng, (4, 5), n_contacts)
    analytic = model.grad_z(z, u, points, k)
    numeric = fd_grad(lambda zz: model.potential(zz, u, points, k), z)
    np.testing.assert_allclose(analytic, numeric, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("n_contacts", [2, 3, 4])
@pytest.mark.parametrize("kind", KINDS)
def test_hessian_matches_finite_differences(rng, n_contacts, kind):
    points, k = random_layout(rng, n_contacts, kind)
    z, u = random_state(rng, (6,), n_contacts)
    analytic = model.hessian_zz(z, u, points, k)
    from_w = fd_hess(lambda zz: model.potential(zz, u, points, k), z)
    scale = np.abs(analytic).max()
    np.testing.assert_allclose(analytic, from_w, atol=1e-5 * scale)
    # and against differences of the (separately verified) gradient
    from_g = np.stack(
        [fd_grad(lambda zz, i=i: model.grad_z(zz, u, points, k)[..., i], z) for i in range(3)],
        axis=-2,
    )
    np.testing.assert_allclose(analytic, from_g, atol=1e-6 * scale)
    np.testing.assert_allclose(analytic, np.swapaxes(analytic, -1, -2), atol=1e-9 * scale)


def test_contact_points_and_normals_closed_form(rng):
    r = 0.047
    z, _ = random_state(rng, (10,), 2)
    c = model.contact_points(z, model.dual_arm_points(r))
    x, y, th = z[:, 0], z[:, 1], z[:, 2]
    np.testing.assert_allclose(c[:, 0], np.stack([x - r * np.cos(th), y - r * np.sin(th)], -1))
    np.testing.assert_allclose(c[:, 1], np.stack([x + r * np.cos(th), y + r * np.sin(th)], -1))
    n = model.contact_normals(z, model.dual_arm_normals())
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1.0)
    np.testing.assert_allclose(n[:, 0], np.stack([-np.cos(th), -np.sin(th)], -1))


def dual_setup(rng, batch=(20,)):
    r, kc = 0.047, 1000.0
    z, u = random_state(rng, batch, 2)
    return r, kc, z, u


def test_dual_arm_gradient_is_eq_W_z(rng):
    r, kc, z, u = dual_setup(rng)
    c = model.contact_points(z, model.dual_arm_points(r))
    d = c[:, 0] - c[:, 1]
    d_perp = np.stack([d[:, 1], -d[:, 0]], -1)  # R(−π/2)(c1 − c2)
    expected = np.stack(
        [
            kc * (2 * z[:, 0] - u[:, 0, 0] - u[:, 1, 0]),
            kc * (2 * z[:, 1] - u[:, 0, 1] - u[:, 1, 1]),
            kc / 2 * np.sum((u[:, 0] - u[:, 1]) * d_perp, -1),
        ],
        -1,
    )
    np.testing.assert_allclose(
        model.grad_z(z, u, model.dual_arm_points(r), kc), expected, atol=1e-10
    )


def test_dual_arm_hessian_is_eq_Hessian_everywhere(rng):
    r, kc, z, u = dual_setup(rng, (7, 3))
    c = model.contact_points(z, model.dual_arm_points(r))
    expected = np.zeros((7, 3, 3, 3))
    expected[..., 0, 0] = expected[..., 1, 1] = 2 * kc
    expected[..., 2, 2] = (
        kc / 2 * np.sum((u[..., 0, :] - u[..., 1, :]) * (c[..., 0, :] - c[..., 1, :]), -1)
    )
    np.testing.assert_allclose(
        model.hessian_zz(z, u, model.dual_arm_points(r), kc), expected, atol=1e-9
    )


@pytest.mark.parametrize("m", [0, 1, 2, 3])
def test_dual_arm_equilibria_and_their_stability(rng, m):
    r, kc, _, u = dual_setup(rng)
    points = model.dual_arm_points(r)
    z_star = model.dual_arm_equilibrium(u, m=m)
    np.testing.assert_allclose(model.grad_z(z_star, u, points, kc), 0.0, atol=1e-9)
    hess = model.hessian_zz(z_star, u, points, kc)
    stable = m % 2 == 0
    assert np.all(model.is_stable(hess) == stable)
    assert np.all(model.is_stable(hess, criterion="det") == stable)
    # the third diagonal entry is ±(k_c/2)|u1 − u2|·2r
    dist = np.linalg.norm(u[:, 0] - u[:, 1], axis=-1)
    np.testing.assert_allclose(hess[:, 2, 2], (1 if stable else -1) * kc * r * dist, rtol=1e-9)


def test_solve_equilibrium_matches_closed_form(rng):
    r, kc, _, u = dual_setup(rng)
    points = model.dual_arm_points(r)
    closed = model.dual_arm_equilibrium(u)
    start = closed + rng.normal(scale=[0.01, 0.01, 0.3], size=closed.shape)
    solved = model.solve_equilibrium(u, points, kc, start)
    np.testing.assert_allclose(solved, closed, atol=1e-9)


@pytest.mark.parametrize("n_contacts", [3, 4])
def test_solve_equilibrium_for_more_contacts(rng, n_contacts):
    points, k = random_layout(rng, n_contacts, "matrix")
    z_true = np.array([0.02, -0.01, 0.4])
    # controls that put a stable equilibrium at z_true: springs pulled outwards
    c = model.contact_points(z_true, points)
    u = c + 0.3 * (c - z_true[:2])
    solved = model.solve_equilibrium(u, points, k, z_true + [0.003, -0.002, 0.05])
    np.testing.assert_allclose(model.grad_z(solved, u, points, k), 0.0, atol=1e-8)
    assert model.is_stable(model.hessian_zz(solved, u, points, k))


def test_solve_equilibrium_reports_failure(rng):
    r, kc, _, u = dual_setup(rng, (3,))
    points = model.dual_arm_points(r)
    with pytest.raises(model.EquilibriumNotConverged, match="no convergence in 1 Newton"):
        model.solve_equilibrium(u, points, kc, np.zeros(3) + [0, 0, 1.0], max_iter=1)
    same = np.array([[0.01, 0.02], [0.01, 0.02]])  # coincident controls: θ undetermined
    with pytest.raises(model.EquilibriumNotConverged, match="singular"):
        model.solve_equilibrium(same, points, kc, np.zeros(3))


def test_is_stable_criteria_differ_where_det_is_not_enough():
    hess = np.diag([-1.0, -2.0, 3.0])
    assert model.is_stable(hess, criterion="det")
    assert not model.is_stable(hess)
    with pytest.raises(ValueError, match="criterion must be"):
        model.is_stable(hess, criterion="trace")


def test_bad_stiffness_is_rejected():
    points = model.dual_arm_points(0.04)
    with pytest.raises(ValueError, match=r"k must be a scalar, shape \(2,\)"):
        model.potential(np.zeros(3), np.zeros((2, 2)), points, np.ones(3))
    with pytest.raises(ValueError, match="symmetric"):
        model.potential(np.zeros(3), np.zeros((2, 2)), points, np.array([[[1, 2], [0, 1]]] * 2))
    with pytest.raises(ValueError, match="r must be positive"):
        model.dual_arm_points(0.0)


def test_contact_jacobian_matches_finite_differences(rng):
    points = rng.uniform(-0.05, 0.05, size=(3, 2))
    z, _ = random_state(rng, (4,), 3)
    jac = model.contact_jacobian(z, points)
    h = 1e-6
    for i in range(3):
        dz = np.zeros(3)
        dz[i] = h
        numeric = model.contact_points(z + dz, points) - model.contact_points(z - dz, points)
        np.testing.assert_allclose(jac[..., i], numeric / (2 * h), atol=1e-8)

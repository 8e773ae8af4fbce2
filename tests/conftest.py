import numpy as np
import pytest

import mcexp  # noqa: F401  (chooses the offscreen GL backend before mujoco is imported)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def random_layout(rng, n_contacts, kind):
    """Random body-frame contact points and a stiffness of the given kind."""
    points = rng.uniform(-0.06, 0.06, size=(n_contacts, 2))
    if kind == "scalar":
        k = 800.0
    elif kind == "per_contact":
        k = rng.uniform(200.0, 2000.0, size=n_contacts)
    else:
        a = rng.normal(size=(n_contacts, 2, 2))
        k = 500.0 * (a @ np.swapaxes(a, -1, -2) + 0.5 * np.eye(2))
    return points, k

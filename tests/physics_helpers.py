"""Control sequences for the physics tests."""

import numpy as np

from mcexp.core.dmp import DMP


def move(sim, u_goal, duration=1.5, hold=0.5):
    """Controls ``(n, 4)``: a smooth Θ = 0 DMP from the start grasp to ``u_goal``, then held."""
    dt = sim.scene.params.timestep
    dmp = DMP(4, 3, duration, dt)
    u = dmp.rollout(np.zeros((4, 3)), sim.u0.ravel(), np.asarray(u_goal).ravel())[1:]
    return np.concatenate([u, np.tile(u[-1], (round(hold / dt), 1))])


def hold(sim, seconds):
    """The start controls held for ``seconds``, shape ``(n, 4)``."""
    return np.tile(sim.u0.ravel(), (round(seconds / sim.scene.params.timestep), 1))


def straight_insertion(sim, duration=2.0, hold=0.5):
    """Straight down from the start to a full insertion at the estimated hole pose."""
    scene = sim.scene
    goal = scene.insertion_goal()
    return move(sim, goal, duration, hold)

"""Training that does not depend on luck: the incumbent, elitist PI-BB, exploration in mm."""

import numpy as np
import pytest

from mcexp.core.dmp import DMP
from mcexp.core.optim import PIBB, make_optimizer
from mcexp.core.optim.pibb import pibb_weights
from mcexp.experiment import train as train_mod
from mcexp.experiment.job import exploration
from mcexp.experiment.objective import Objective
from mcexp.experiment.train import TrainState, improvement, train
from mcexp.sim.rollout import Simulator
from mcexp.sim.scene import build_scene


def test_exploration_moves_each_control_by_sigma():
    """One standard deviation of any single weight moves its control by sigma at most."""
    dmp = DMP(4, 6, 2.0, 0.01)
    sigma = exploration(dmp, 0.004)
    u0, ut = np.zeros(4), np.ones(4)
    base = dmp.rollout(np.zeros(dmp.shape), u0, ut)
    for j in range(dmp.n_weights):
        theta = np.zeros(dmp.n_weights)
        theta[j] = sigma[j]
        moved = dmp.rollout(theta.reshape(dmp.shape), u0, ut) - base
        k = j // dmp.n_basis
        assert np.abs(moved[:, k]).max() == pytest.approx(0.004, rel=1e-9)
        assert np.abs(np.delete(moved, k, axis=1)).max() == 0.0


def test_elitist_pibb_averages_the_elite_with_the_samples(rng):
    opt = PIBB(np.zeros(3), 0.1, popsize=4, eliteness=5.0, elitist=True)
    samples = opt.ask(rng)
    costs = np.array([3.0, 2.0, 5.0, 4.0])
    elite = np.array([1.0, -1.0, 0.5])
    opt.tell(samples, costs, elite=(elite, 1.0))
    w = pibb_weights(np.append(costs, 1.0), 5.0)
    np.testing.assert_allclose(opt.mean, w @ np.vstack([samples, elite]))
    plain = PIBB(np.zeros(3), 0.1, popsize=4, eliteness=5.0)
    plain.tell(samples, costs, elite=(elite, 1.0))  # not elitist: the elite is ignored
    np.testing.assert_allclose(plain.mean, pibb_weights(costs, 5.0) @ samples)


class Bowl:
    """A stand-in objective: J(Θ) = |Θ − c|² + 1, with the attributes train() reads."""

    def __init__(self, dim=6):
        self.dmp = DMP(2, dim // 2, 0.2, 0.01)
        self.weights = np.ones(1)
        self.centre = np.linspace(-1, 1, dim)

    def evaluate(self, theta):
        flat = theta.reshape(theta.shape[0], -1)
        j = ((flat - self.centre) ** 2).sum(axis=1) + 1.0

        class Ev:
            pass

        ev = Ev()
        ev.total = j[:, None]
        ev.weighted = j
        ev.components = {name: j[:, None] for name in train_mod.COMPONENTS if name != "total"}
        ev.diverged = np.zeros((len(j), 1), dtype=bool)
        return ev


@pytest.mark.parametrize("name", ["pibb", "cmaes"])
def test_the_incumbent_is_the_cheapest_policy_evaluated(name):
    bowl = Bowl()
    opt = make_optimizer(name, np.zeros(6), 0.3, popsize=5)
    seen = []
    original = bowl.evaluate

    def recording(theta):
        ev = original(theta)
        seen.append((theta.reshape(theta.shape[0], -1), ev.weighted))
        return ev

    bowl.evaluate = recording
    state = train(bowl, TrainState(opt, np.random.default_rng(1)), updates=15, progress=False)
    thetas = np.concatenate([t for t, _ in seen])
    costs = np.concatenate([c for _, c in seen])
    assert state.best_cost == costs.min()
    np.testing.assert_array_equal(state.best_theta, thetas[np.argmin(costs)])
    best = [row["best_total"] for row in state.curve]
    assert all(b >= a for a, b in zip(best[1:], best, strict=False))  # never rises
    assert state.best_cost <= state.curve[0]["mean_total"]


def test_a_plateau_is_not_convergence():
    """A curve stuck at its start trains to the last update; one that improved and then
    stopped improving converges after `patience` updates once the search has concentrated,
    and not while it still explores broadly."""
    flat = [{"mean_total": 10.0, "best_total": 10.0, "sigma": 0.01}] * 30
    assert improvement(flat) == 0.0
    assert not train_mod.converged(flat, tol=1e-3, patience=10)
    improved = [{"mean_total": 10.0, "best_total": 10.0, "sigma": 1.0}] + [
        {"mean_total": 5.0, "best_total": 5.0, "sigma": 0.2}
    ] * 11
    assert improvement(improved) == pytest.approx(0.5)
    assert train_mod.converged(improved, tol=1e-3, patience=10)
    assert not train_mod.converged(improved[:10], tol=1e-3, patience=10)
    broad = [{**row, "sigma": 0.3} for row in improved]  # still exploring: keep going
    assert not train_mod.converged(broad, tol=1e-3, patience=10)
    moving = [*improved[:-1], {"mean_total": 4.0, "best_total": 4.0, "sigma": 0.2}]
    assert not train_mod.converged(moving, tol=1e-3, patience=10)


def test_a_real_training_never_ends_above_its_start():
    """pih at smoke size under the paper's camera: the returned policy costs what its
    incumbent cost when it was evaluated (deterministic physics), and no more than the
    straight insertion it started from."""
    from mcexp.core.uncertainty import PoseUncertainty, sample_hole_poses

    scene = build_scene("pih")
    dmp = DMP(4, 3, 0.6, 0.01)
    poses = sample_hole_poses(np.random.default_rng(0), PoseUncertainty(), scene.params, 3)
    goal = scene.insertion_goal().ravel()
    with Simulator(scene, nthread=1) as sim:
        obj = Objective(sim, dmp, poses, goal)
        opt = make_optimizer("pibb", np.zeros(dmp.n_weights), exploration(dmp, 0.005), popsize=4)
        state = train(obj, TrainState(opt, np.random.default_rng(2)), updates=4, progress=False)
        again = obj.evaluate(state.best_theta.reshape(1, *dmp.shape)).weighted[0]
    assert again == pytest.approx(state.best_cost, rel=1e-12)
    assert state.best_cost <= state.curve[0]["mean_total"]


def test_reused_samples_keep_exact_costs_and_each_update_counts_its_rollouts():
    """PI-BB with reuse in a real training: the first update simulates R samples and the mean
    on every scenario, later ones R − K; a kept sample's cost is what simulating it again
    gives (deterministic physics, the same scenarios in every update)."""
    from mcexp.core.uncertainty import PoseUncertainty, sample_hole_poses

    scene = build_scene("pih")
    dmp = DMP(4, 3, 0.6, 0.01)
    poses = sample_hole_poses(np.random.default_rng(0), PoseUncertainty(), scene.params, 3)
    with Simulator(scene, nthread=1) as sim:
        obj = Objective(sim, dmp, poses, scene.insertion_goal().ravel())
        opt = PIBB(np.zeros(dmp.n_weights), exploration(dmp, 0.005), popsize=4, reuse=2)
        state = train(obj, TrainState(opt, np.random.default_rng(2)), updates=3, progress=False)
        again = obj.evaluate(opt.kept.reshape(-1, *dmp.shape)).weighted
    assert [row["simulated"] for row in state.curve] == [(4 + 1) * 3, (2 + 1) * 3, (2 + 1) * 3]
    np.testing.assert_allclose(again, opt.kept_costs, rtol=1e-12)
    assert opt.kept_costs.tolist() == sorted(opt.kept_costs)

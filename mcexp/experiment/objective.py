"""The batch evaluation of a training update: Θ (R, K, P) → DMP → R×S rollouts → costs.

"Perform a rollout" (parameters → trajectories) and "evaluate a rollout" (trajectories →
costs) are kept apart: :meth:`Objective.simulate` and :func:`trajectory_costs`.  All ``R × S``
rollouts of an update go to MuJoCo in one batch; the costs are vectorised over ``(R, S, time)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mcexp.core import costs
from mcexp.core.dmp import DMP
from mcexp.core.world import TrialPhysics
from mcexp.sim.rollout import Simulator, Trajectories

__all__ = ["Evaluation", "Objective", "divergence_penalty", "trajectory_costs"]


def trajectory_costs(
    traj: Trajectories,
    theta: np.ndarray,
    z_tgt: np.ndarray,
    sim: Simulator,
    params: costs.CostParams,
    *,
    every: int = 1,
) -> dict[str, np.ndarray]:
    """Eq. J_i for every rollout of ``traj`` (batch ``B``), each component labelled.

    ``theta (B, K, P)`` the weights that produced each rollout, ``z_tgt (B, 3)`` its target.
    The integrals sample the state at the end of every ``every``-th physics step, the moments
    the policy's samples ``u(t_k)`` were reached (``dt = every · timestep``); the terminal cost
    uses the last step.  The model's contact points, normals and stiffness are the scene's
    (Eq. arm2center, ``k_c``).
    """
    scene = sim.scene
    z = traj.z[:, every - 1 :: every]
    u = traj.controls[:, every - 1 :: every]
    with np.errstate(invalid="ignore", over="ignore"):
        return costs.total_cost(
            z,
            u,
            theta,
            z_tgt,
            points=scene.points,
            normals=scene.normals,
            k=scene.params.kc,
            dt=scene.params.timestep * every,
            params=params,
        )


def divergence_penalty(total: np.ndarray, diverged: np.ndarray) -> np.ndarray:
    """Replace the cost of diverged (or non-finite) rollouts by a finite penalty.

    The penalty is the worst finite cost of the batch plus its spread, so a diverged rollout
    ranks last without stretching the scale that PI-BB's soft-max normalises by; if nothing in
    the batch is finite it is ``costs.COST_CAP``.
    """
    total = np.asarray(total, dtype=float)
    bad = np.asarray(diverged, dtype=bool) | ~np.isfinite(total)
    if not bad.any():
        return total
    good = total[~bad]
    penalty = good.max() + (good.max() - good.min()) + 1.0 if good.size else costs.COST_CAP
    return np.where(bad, min(penalty, costs.COST_CAP), total)


@dataclass
class Evaluation:
    """Costs of one update: ``components`` each ``(R, S)``, ``total (R, S)`` after the
    divergence penalty, ``weighted (R,)`` = Σ_s p_s J_r,s (Eq. eq:cost), ``diverged (R, S)``,
    and the trajectories (batch ``R·S``, scenario index fastest)."""

    components: dict[str, np.ndarray]
    total: np.ndarray
    weighted: np.ndarray
    diverged: np.ndarray
    trajectories: Trajectories


class Objective:
    """Robust cost of DMP weights over ``S`` scenarios (hole poses with probabilities ``p_s``).

    The policy runs at its own rate: each DMP sample ``u(t_k)`` is held for the
    ``dmp.dt / timestep`` physics steps that follow it (a zero-order hold, like a robot's
    impedance controller receiving set points at ``1/dmp.dt`` Hz).

    Args:
        sim: the simulator (its settled start gives ``u0``).
        dmp: the policy; its ``dt`` must be a whole multiple of the scene's timestep.
        poses: scenario hole poses ``(S, 3)``.
        weights: ``p_s`` ``(S,)``; default uniform.  Normalised to sum to one.
        goal: the DMP goal ``uT`` ``(K,)``, from the estimated hole pose (Section II-D).
        params: the cost's weights and constants.
        physics: each scenario's physics (``S`` trials of :class:`~mcexp.core.world.TrialPhysics`);
            default: the model's.  The cost's model (contact points, ``k_c``) stays the
            planner's: the physics is what the world does, not what the planner knows.
    """

    def __init__(
        self,
        sim: Simulator,
        dmp: DMP,
        poses: np.ndarray,
        goal: np.ndarray,
        *,
        weights: np.ndarray | None = None,
        params: costs.CostParams | None = None,
        physics: TrialPhysics | None = None,
    ):
        ratio = dmp.dt / sim.scene.params.timestep
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError(
                f"policy dt ({dmp.dt}) must be a whole multiple of the scene "
                f"timestep ({sim.scene.params.timestep})"
            )
        self.sim, self.dmp, self.substeps = sim, dmp, round(ratio)
        self.poses = np.atleast_2d(np.asarray(poses, dtype=float))
        s = self.poses.shape[0]
        w = np.full(s, 1.0 / s) if weights is None else np.asarray(weights, dtype=float)
        if w.shape != (s,) or np.any(w < 0) or not w.sum() > 0:
            raise ValueError(f"weights must be {s} non-negative numbers with a positive sum")
        self.weights = w / w.sum()
        self.goal = np.asarray(goal, dtype=float)
        self.params = params or costs.CostParams(mu=sim.scene.params.mu)
        self.targets = sim.scene.target_pose(self.poses)
        if physics is not None and len(physics) != s:
            raise ValueError(f"physics has {len(physics)} trials for {s} scenarios")
        self.physics = physics

    def controls(self, theta: np.ndarray) -> np.ndarray:
        """Physics-rate controls ``(R, (n_steps − 1)·substeps, K)``: ``u(t_1) … u(T)``, each
        held for ``substeps`` steps (``u(t_k)`` is the target while the state moves toward
        ``t_k``)."""
        u = self.dmp.rollout(theta, self.sim.u0.ravel(), self.goal)[..., 1:, :]
        return np.repeat(u, self.substeps, axis=-2)

    def simulate(self, theta: np.ndarray) -> Trajectories:
        """All ``R × S`` rollouts in one batch (scenario index fastest)."""
        u = self.controls(theta)
        r, s = u.shape[0], self.poses.shape[0]
        physics = None if self.physics is None else self.physics.take(np.tile(np.arange(s), r))
        return self.sim.rollout(np.repeat(u, s, axis=0), np.tile(self.poses, (r, 1)), physics)

    def evaluate(self, theta: np.ndarray) -> Evaluation:
        """Costs of ``theta (R, K, P)`` over every scenario."""
        theta = np.asarray(theta, dtype=float)
        r, s = theta.shape[0], self.poses.shape[0]
        traj = self.simulate(theta)
        comps = trajectory_costs(
            traj,
            np.repeat(theta, s, axis=0),
            np.tile(self.targets, (r, 1)),
            self.sim,
            self.params,
            every=self.substeps,
        )
        comps = {k: v.reshape(r, s) for k, v in comps.items()}
        diverged = traj.diverged.reshape(r, s)
        total = divergence_penalty(comps["total"], diverged)
        return Evaluation(
            components=comps,
            total=total,
            weighted=total @ self.weights,
            diverged=diverged,
            trajectories=traj,
        )

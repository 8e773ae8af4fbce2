"""Evaluation of a trained policy on paired test trials.

The test hole poses are drawn by :func:`mcexp.core.uncertainty.sample_hole_poses` with the
evaluation's own seed, so they are independent of the training scenarios and the same for every
policy evaluated with that seed: base and robust DMPs face identical trials.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from mcexp.core import model as quasistatic
from mcexp.core.uncertainty import PoseUncertainty, sample_hole_poses
from mcexp.core.world import TrialPhysics, apply_bias, sample_bias, sample_physics
from mcexp.experiment.config import pose_uncertainty, world_ranges
from mcexp.experiment.objective import Objective
from mcexp.experiment.result import VALIDATION_TRIALS, Evaluation
from mcexp.sim.rollout import Trajectories
from mcexp.sim.success import SuccessCriteria, entry_tilt, grasp_mode, judge

__all__ = [
    "PROXY_STREAM",
    "VALIDATION_SEED",
    "VALIDATION_TRIALS",
    "evaluate_policy",
    "evaluate_trials",
    "evaluation_metrics",
    "lateral_travel",
    "proxy_trials",
    "trial_poses",
    "trial_rows",
    "validation_poses",
]

VALIDATION_SEED = 7919
"""The entropy of the validation poses that learning curves are measured on: not the test
trials' (``eval.seed``) and not a training seed's, so a curve never looks at the held-out
trials."""


def trial_poses(
    seed: int | list[int], uncertainty: PoseUncertainty, geometry, trials: int
) -> np.ndarray:
    """The ``trials`` test hole (entrance) poses of ``seed`` (an int or a list of ints, the
    entropy of the generator), shape ``(trials, 3)``; ``geometry``: the scene's parameters
    (where the uncertainty's frame sits)."""
    return sample_hole_poses(np.random.default_rng(seed), uncertainty, geometry, trials)


def validation_poses(
    seed: int, uncertainty: PoseUncertainty, geometry, trials: int = VALIDATION_TRIALS
) -> np.ndarray:
    """The fixed validation hole poses ``(trials, 3)`` of training seed ``seed``: every method
    trained with that seed (PI-BB, CMA-ES, reinforcement learning) has its learning curve
    measured on the same poses, drawn as :func:`trial_poses` draws with the entropy
    ``[VALIDATION_SEED, seed]``."""
    return trial_poses([VALIDATION_SEED, seed], uncertainty, geometry, trials)


def evaluate_policy(
    objective: Objective, theta: np.ndarray, criteria: SuccessCriteria | None = None
) -> list[dict]:
    """:func:`evaluate_trials`' rows alone."""
    return evaluate_trials(objective, theta, criteria)[0]


def evaluate_trials(
    objective: Objective, theta: np.ndarray, criteria: SuccessCriteria | None = None
) -> tuple[list[dict], Trajectories]:
    """Simulate ``theta (K, P)`` on every pose of ``objective`` (the trials): one row each.

    A row holds the trial index, the hole's offset from the estimate (mm, mm, deg), success,
    the failure reason, the peg depth, the final tilt, the trial's cost, the fraction of time
    the controls crossed the contacts (``(u1 − u2)·(c1 − c2) <= 0``, Eq. c_st:dual), the
    object's largest rotation from its start, and the mean pad squeeze force.  Returns the
    rows and the trials' trajectories.
    """
    ev = objective.evaluate(np.asarray(theta, dtype=float)[None])
    scene = objective.sim.scene
    rows = trial_rows(ev.trajectories, ev.total[0], objective.poses, scene, criteria)
    return rows, ev.trajectories


def lateral_travel(traj: Trajectories, params) -> np.ndarray:
    """How far the tips travel sideways over a trial (m, ``(B,)``): the range of the tips'
    mean position across the hole's axis (the fixture frame's x), from the start to the end.

    With the tilt at entry (:func:`~mcexp.sim.success.entry_tilt`) and the largest rotation it
    tells a strategy: a straight insertion travels only the hole's offset, a policy that
    slides along the fixture or searches for the hole travels more.
    """
    tips = np.stack([params.peg_offsets, np.full(params.n_pegs, -params.tip_drop)], -1)
    world = quasistatic.contact_points(traj.z, tips).mean(axis=-2)  # (B, T, 2)
    hole = traj.fixture
    c, s = np.cos(hole[:, 2:]), np.sin(hole[:, 2:])  # (B, 1)
    across = c * (world[..., 0] - hole[:, None, 0]) + s * (world[..., 1] - hole[:, None, 1])
    with np.errstate(invalid="ignore"):
        return np.nanmax(across, axis=-1) - np.nanmin(across, axis=-1)


def trial_rows(
    traj: Trajectories, cost, poses, scene, criteria: SuccessCriteria | None = None
) -> list[dict]:
    """One row per trial of ``traj`` (see :func:`evaluate_trials`): ``cost (B,)`` each
    trial's cost, ``poses (B, 3)`` its hole pose, ``scene`` the scene it ran in."""
    params = scene.params
    outcome = judge(traj, params, criteria or SuccessCriteria())
    crossed = np.mean(~(grasp_mode(traj) > 0), axis=-1)
    rotation = np.rad2deg(np.nanmax(np.abs(traj.z[..., 2] - traj.z[:, :1, 2]), axis=-1))
    squeeze = np.nanmean(traj.normal_force, axis=(-1, -2))
    entry = np.rad2deg(entry_tilt(traj, params))
    travel = lateral_travel(traj, params)
    estimate = scene.nominal_pose()
    rows = []
    for i, pose in enumerate(poses):
        dx, dy, dth = pose - estimate
        rows.append(
            {
                "trial": i,
                "dx_mm": dx * 1e3,
                "dy_mm": dy * 1e3,
                "dtheta_deg": float(np.rad2deg(dth)),
                "success": bool(outcome.success[i]),
                "reason": str(outcome.reason[i]),
                "depth_mm": float(outcome.depth[i].min() * 1e3),
                "tilt_deg": float(np.rad2deg(outcome.angle_error[i])),
                "cost": float(cost[i]),
                "crossed_fraction": float(crossed[i]),
                "max_rotation_deg": float(rotation[i]),
                "mean_squeeze_N": float(squeeze[i]),
                "entry_tilt_deg": float(entry[i]),
                "lateral_travel_mm": float(travel[i] * 1e3),
            }
        )
    return rows


PROXY_STREAM = 1
"""The proxy's draws come from ``default_rng([eval.seed, seed, PROXY_STREAM])``: independent of
the trial poses (``[eval.seed, seed]``), so a trial has the same hole in both worlds."""


def proxy_trials(cfg, geometry, timestep: float) -> tuple[np.ndarray, TrialPhysics, np.ndarray]:
    """The proxy's test trials of ``(eval.seed, seed)``: hole poses ``(trials, 3)`` (the sim
    trials moved by the run's camera bias), each trial's physics, and the bias ``(3,)``."""
    unc, ranges = pose_uncertainty(cfg), world_ranges(cfg)
    poses = trial_poses([cfg.eval.seed, cfg.seed], unc, geometry, cfg.eval.trials)
    rng = np.random.default_rng([cfg.eval.seed, cfg.seed, PROXY_STREAM])
    bias = sample_bias(rng, ranges)
    physics = sample_physics(rng, ranges, cfg.eval.trials, timestep)
    return apply_bias(poses, bias, unc.lever(geometry)), physics, bias


def evaluation_metrics(rows: list[dict], proxy_rows: list[dict] | None) -> Evaluation:
    """The metrics of the test trials (``rows``, and ``proxy_rows`` in the proxy world)."""
    reasons = pd.Series([r["reason"] for r in rows]).value_counts().to_dict()
    tilts = [r["entry_tilt_deg"] for r in rows]
    return Evaluation(
        success=int(sum(r["success"] for r in rows)),
        trials=len(rows),
        reasons={str(k): int(v) for k, v in reasons.items()},
        success_proxy=None if proxy_rows is None else int(sum(r["success"] for r in proxy_rows)),
        success_straight=int(sum(r["straight_success"] for r in rows)),
        median_entry_tilt_deg=float(np.nanmedian(np.abs(tilts)))
        if np.any(np.isfinite(tilts))
        else None,
        crossed_fraction=float(np.mean([r["crossed_fraction"] for r in rows])),
        max_rotation_deg=float(np.max([r["max_rotation_deg"] for r in rows])),
        mean_squeeze_N=float(np.mean([r["mean_squeeze_N"] for r in rows])),
    )

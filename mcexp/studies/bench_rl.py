"""``mcexp bench --ppo``: PPO's training against the robust DMP's, per physics step, side by side.

The reinforcement-learning baseline is compared with the robust DMP at equal physics steps
(``rl.budget``), so its wall time per physics step is what a comparison at ten times the
budget costs.  In one process, on the default ``pih`` row (``+task=pih method=ppo``, the job's
own config) and with the same threads, this times interleaved rounds of:

(f) PPO learning (:func:`mcexp.experiment.rl.ppo_model`: ``rl.n_envs`` replicas of the
    environment stepped together, their physics in one ``mujoco.rollout`` call on the
    threads, the batched cost, then
    stable-baselines3's gradient epochs) for ``--iterations`` of its rollout-and-update
    iterations, ``rl.n_envs × rl.n_steps`` policy steps each;
(g) one update of the robust DMP's training (the real loop, :func:`mcexp.experiment.train.
    train`: R = 15 samples and the mean on S = 20 scenarios under the job's cost);

and prints each one's wall time per physics step and their ratio f/g, from the best times and
as the median of each round's own ratio (:func:`mcexp.studies.timing.paired_ratio`).  The last
line is one JSON object.  Needs the ``rl`` extra.
"""

from __future__ import annotations

import json
import os
import time

import numpy as np

from mcexp.core.optim import PIBB
from mcexp.core.uncertainty import sample_hole_poses
from mcexp.experiment import rl
from mcexp.experiment.config import (
    compose_config,
    cost_params,
    policy_dmp,
    pose_uncertainty,
    validate,
)
from mcexp.experiment.env import Stepper
from mcexp.experiment.job import exploration
from mcexp.experiment.objective import Objective
from mcexp.experiment.train import TrainState, train
from mcexp.sim.rollout import Simulator
from mcexp.sim.scene import build_scene
from mcexp.studies.timing import _rounds, paired_ratio

__all__ = ["R_DMP", "S_DMP", "ppo_against_dmp"]

R_DMP, S_DMP = 15, 20
"""The robust DMP's update timed: R samples and the mean, each on S scenarios."""


def _dmp_update(cfg, threads: int):
    """A function running one more update of a robust PI-BB training of ``cfg``'s row, its
    physics steps per update, and the simulator to close."""
    params = validate(cfg)
    scene = build_scene(params)
    sim = Simulator(scene, nthread=threads)
    dmp = policy_dmp(cfg)
    poses = sample_hole_poses(np.random.default_rng(0), pose_uncertainty(cfg), params, S_DMP)
    goal = scene.insertion_goal().ravel()
    objective = Objective(sim, dmp, poses, goal, params=cost_params(cfg, params))
    state = TrainState(
        PIBB(np.zeros(dmp.n_weights), exploration(dmp, 0.005), popsize=R_DMP),
        np.random.default_rng(0),
    )

    def update():
        train(objective, state, updates=state.updates_done + 1, progress=False)

    steps = (R_DMP + 1) * S_DMP * objective.controls(np.zeros((1, *dmp.shape))).shape[-2]
    return update, steps, sim


def _timed(obj, name: str) -> list[float]:
    """Wrap ``obj.name`` so that each call's seconds are appended to the returned list."""
    times: list[float] = []
    inner = getattr(obj, name)

    def wrapped(*args, **kwargs):
        start = time.perf_counter()
        try:
            return inner(*args, **kwargs)
        finally:
            times.append(time.perf_counter() - start)

    setattr(obj, name, wrapped)
    return times


def _print(result: dict, iterations: int, n_envs: int, n_steps: int) -> None:
    """The human-readable lines of (f), (g) and f/g."""
    best = (result["ppo_s_per_step"], result["dmp_s_per_step"])
    ppo_steps, dmp_steps = result["ppo_steps_per_round"], result["dmp_steps_per_round"]
    train_share, threads, repeat = result["ppo_train_share"], result["threads"], result["repeat"]
    print(
        f"(f) PPO learning, {iterations} iterations of {n_envs} x {n_steps} policy steps "
        f"({ppo_steps:,} physics steps): {best[0] * 1e6:.1f} us a physics step"
    )
    print(
        f"    of which stable-baselines3's gradient epochs {train_share:.0%}; the rest (the "
        f"environments' steps and the policy's actions) alone over (g): "
        f"{result['ppo_collect_over_dmp']:.2f}"
    )
    print(
        f"(g) one robust PI-BB update, R = {R_DMP}, S = {S_DMP} ({dmp_steps:,} physics steps): "
        f"{best[1] * 1e6:.1f} us a physics step"
    )
    print(
        f"f/g = {result['ppo_over_dmp']:.2f} (best times; paired per round, median of "
        f"{repeat}: {result['ppo_over_dmp_paired']:.2f}), {threads} thread(s)"
    )


def ppo_against_dmp(
    *, repeat: int = 3, iterations: int = 2, threads: int | None = None, overrides=()
) -> dict:
    """Time (f) and (g) (module docstring) in ``repeat`` interleaved rounds; print and return
    the seconds per physics step of each and their ratio."""
    threads = threads or os.cpu_count() or 1
    cfg = compose_config(["+task=pih", "method=ppo", *overrides])
    r = cfg.rl
    with Stepper(threads) as stepper:
        model, _ = rl.ppo_model(cfg, stepper)
        env = model.get_env().venv.envs[0]
        per_round = iterations * r.n_envs * r.n_steps  # policy steps
        ppo_steps = per_round * env.span

        trained = _timed(model, "train")  # the gradient epochs' share of (f)

        def ppo():
            model.learn(total_timesteps=per_round, reset_num_timesteps=False)

        update, dmp_steps, sim = _dmp_update(cfg, threads)
        try:
            ppo()  # the first iteration builds what later ones reuse: not timed
            trained.clear()
            times = _rounds(ppo, update, repeat=repeat)
        finally:
            sim.close()
    per_step = times / np.array([ppo_steps, dmp_steps])
    best = per_step.min(axis=0)
    train_share = float(np.sum(trained) / times[:, 0].sum())
    result = {
        "ppo_s_per_step": float(best[0]),
        "dmp_s_per_step": float(best[1]),
        "ppo_over_dmp": float(best[0] / best[1]),
        "ppo_over_dmp_paired": paired_ratio(per_step, 0, 1),
        "ppo_train_share": train_share,
        "ppo_collect_over_dmp": float(
            np.median(per_step[:, 0] * (1 - train_share) / per_step[:, 1])
        ),
        "ppo_steps_per_round": int(ppo_steps),
        "dmp_steps_per_round": int(dmp_steps),
        "n_envs": int(r.n_envs),
        "threads": int(threads),
        "repeat": int(repeat),
    }
    _print(result, iterations, r.n_envs, r.n_steps)
    print(json.dumps(result))
    return result

"""``mcexp exploration SWEEP... --out DIR [--draws K]``: what a PPO job's policy costs, term
by term, acting as it trained (its Gaussian exploration) and as it is tested (its mean
action), on the validation poses of its seed.

A PPO learning curve's ``mean_total`` is the mean cost of its last 100 training episodes,
which act under the policy's exploration noise; its trials and its validation success act
with the mean action.  The two can differ by orders of magnitude (a curve point of 59,827
where the tested policy costs about 680 an episode), and this study says where that comes
from.  For every PPO job (``method.name == "ppo"``) under the sweeps, on the validation
poses of its seed (:func:`mcexp.experiment.evaluate.validation_poses`: never its test
trials), in the model's physics (as the job's own validation curve), with its saved policy
on stable-baselines3's own network where the rl extra is installed (a job's recorded episodes
again to the last bit), else on :class:`mcexp.experiment.rl.SavedPolicy`'s NumPy copy of it
(equal to float32's rounding, which a closed-loop episode in contact can turn into another
outcome):

- ``mean``: the deterministic action, as its trials were made;
- ``exploring``: the mean action plus the policy's Gaussian noise, ``N(0, exp(log_std)²)``
  per action dimension, clipped to the action space as stable-baselines3 clips a sampled
  action before stepping; ``--draws K`` episodes a pose, the noise drawn from the job's seed
  (the distribution of the training's actions, not its draws).

Every episode is judged (:func:`mcexp.experiment.evaluate.trial_rows`, the job's criteria)
and its cost split into the terms of Eq. J_i
(:func:`mcexp.experiment.objective.trajectory_costs` at the policy's steps, ``Θ = 0``: a
PPO policy has no DMP weights, hence no regularisation term); their sum is the episode's
cost as the environment paid it (a test), a diverged episode aside (its ``DIVERGED_COST``).
``saturated`` marks an episode whose terminal term is within 1 % of its bound, ``α1 C`` per
peg under a saturating tip cost (:func:`mcexp.core.costs.tip_terminal_cost`): a miss so far
that the terminal cost no longer tells it from any other miss.

Writes ``episodes.csv`` (one row per job, mode, pose and draw), ``summary.csv`` (one row per
job and mode: the exploration's standard deviation, the success rate, the reasons, the share
of saturated episodes, the mean of each term, the median, 99th percentile and largest J, and
the share of episodes above 10 times the median) and the figure ``exploration.png``/``.svg``
(:func:`mcexp.analysis.plots.baselines.exploration_figure`).
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from mcexp.analysis import plots
from mcexp.analysis.baselines import method_label
from mcexp.analysis.plots.baselines import exploration_figure
from mcexp.analysis.refusal import refuse, refuse_missing
from mcexp.core import costs
from mcexp.experiment.config import ConfigError, criteria, pose_uncertainty, scene_params
from mcexp.experiment.evaluate import trial_rows, validation_poses
from mcexp.experiment.jobfolder import (
    check_out,
    find_jobs,
    read_config,
    read_metrics,
    read_rl_policy,
    write_csv,
)
from mcexp.experiment.objective import trajectory_costs
from mcexp.experiment.provenance import made_by

__all__ = [
    "MODES",
    "TERMS",
    "episodes",
    "exploring_policy",
    "main",
    "policy_episodes",
    "study",
    "summary",
]

MODES = ("mean", "exploring")
"""How the policy acts: its mean action, or the mean plus its own Gaussian noise."""
TERMS = ("terminal", "friction", "squeeze", "stability")
"""The terms of Eq. J_i a PPO episode pays (no DMP weights: no regularisation)."""
SATURATED = 0.99
"""An episode's terminal term is saturated at this fraction of its bound."""
TAIL = 10.0
"""An episode is in the tail above this multiple of its job and mode's median J."""


def exploring_policy(policy, log_std: np.ndarray, rng: np.random.Generator):
    """``policy``'s action plus ``N(0, exp(log_std)²)`` noise per dimension, clipped to the
    action space ``[−1, 1]`` (as stable-baselines3 steps a sampled action)."""
    std = np.exp(np.asarray(log_std, dtype=float))

    def act(obs):
        mean = np.asarray(policy(obs), dtype=float)
        return np.clip(mean + std * rng.standard_normal(mean.shape), -1.0, 1.0)

    return act


def _torch_mean_action(policy, arrays: dict, env, cfg):
    """The mean action before its clip computed by stable-baselines3's own network (the
    saved weights loaded into PPO's policy, one PyTorch thread as in training), or None
    where the rl extra is not installed.  NumPy's float32 sums run in another order than
    PyTorch's: the actions differ by about 1e-7, and a closed-loop episode in contact can
    turn that into another outcome, so the recorded runs are replayed on PyTorch where it
    is at hand."""
    from mcexp.experiment import rl

    try:
        torch, PPO, _, DummyVecEnv, _ = rl._sb3()
    except ConfigError:
        return None
    torch.set_num_threads(1)
    model = PPO(
        "MlpPolicy",
        DummyVecEnv([lambda: env]),
        policy_kwargs={"net_arch": [cfg.rl.hidden, cfg.rl.hidden]},
        device="cpu",
    )
    state = {k[len("policy/") :]: torch.as_tensor(v) for k, v in arrays.items() if "/" in k}
    model.policy.load_state_dict(state)
    model.policy.set_training_mode(False)

    def act(obs):
        with torch.no_grad():
            x = torch.as_tensor(policy.normalised(obs))
            return model.policy.get_distribution(x).mode().numpy().astype(float)

    return act


def _bound(params: costs.CostParams) -> float:
    """The largest terminal term an episode can pay (``α1 C`` per peg), or ``inf`` where the
    terminal cost does not saturate."""
    if params.terminal_space != "tip" or params.capture is None:
        return float("inf")
    return params.alpha[0] * params.capture * len(params.tips)


def policy_episodes(
    cfg, arrays: dict, poses: np.ndarray, draws: int, rng, *, on_torch: bool = True
) -> pd.DataFrame:
    """One row per episode of the saved policy ``arrays`` (``rl_policy.npz``'s) in ``cfg``'s
    environment on ``poses``: each mode of :data:`MODES` (``exploring``: ``draws`` episodes a
    pose, the noise from ``rng``), its outcome, its cost as paid and split into
    :data:`TERMS`, and whether its terminal term is saturated (``terminal_bound``: ``α1 C``
    per peg, ``inf`` for a cost that does not saturate; ``network``: ``pytorch`` where the
    actions came from stable-baselines3's network, ``numpy`` from
    :class:`~mcexp.experiment.rl.SavedPolicy`'s, which ``on_torch=False`` or a missing rl
    extra chooses)."""
    from mcexp.experiment import rl  # the environment needs gymnasium: the pipeline extra

    policy = rl.SavedPolicy(arrays)
    env = rl._make_env(cfg)
    scene, params = env.scene, env.cost
    bound = _bound(params)
    log_std = np.asarray(arrays["policy/log_std"], dtype=float)
    mean = _torch_mean_action(policy, arrays, env, cfg) if on_torch else None
    network = "numpy" if mean is None else "pytorch"
    mean = policy.mean_action if mean is None else mean
    tables = []
    for mode in MODES:
        repeat = 1 if mode == "mean" else draws
        batch = np.repeat(poses, repeat, axis=0)
        if mode == "mean":
            act = lambda obs: np.clip(mean(obs), -1.0, 1.0)  # noqa: E731  predict's action
        else:
            act = exploring_policy(mean, log_std, rng)
        ep = rl.run_episodes(env, act, batch)
        traj = ep.trajectories
        targets = np.stack([scene.target_pose(p) for p in batch])
        theta = np.zeros((len(batch), 1, 1))
        terms = trajectory_costs(traj, theta, targets, env.sim, params, every=env.substeps)
        rows = pd.DataFrame(trial_rows(traj, ep.cost, batch, scene, criteria(cfg)))
        std = float(np.mean(np.exp(log_std))) if mode == "exploring" else 0.0
        tables.append(
            pd.DataFrame(
                {
                    "mode": mode,
                    "pose": np.repeat(np.arange(len(poses)), repeat),
                    "draw": np.tile(np.arange(repeat), len(poses)),
                    "success": rows["success"].to_numpy(bool),
                    "reason": rows["reason"].to_numpy(str),
                    "diverged": traj.diverged,
                    "cost": ep.cost,
                    **{t: terms[t] for t in TERMS},
                    "terminal_bound": bound,
                    "saturated": terms["terminal"] >= SATURATED * bound,
                    "exploration_std": std,
                    "network": network,
                }
            )
        )
    env.close()
    return pd.concat(tables, ignore_index=True)


def episodes(job: str | Path, draws: int = 10) -> pd.DataFrame:
    """:func:`policy_episodes` of ``job``'s saved policy on its seed's validation poses (the
    noise drawn from its seed), with the columns that say which job it is."""
    job = Path(job)
    cfg, m = read_config(job), read_metrics(job)
    if m.identity.method != "ppo":
        raise ValueError(f"{job}: method {m.identity.method!r} is not ppo")
    poses = validation_poses(int(cfg.seed), pose_uncertainty(cfg), scene_params(cfg))
    rng = np.random.default_rng([int(cfg.seed), 1])
    table = policy_episodes(cfg, read_rl_policy(job), poses, draws, rng)
    identity = {
        "job": f"{job.parent.name}/{job.name}",
        "task": m.identity.task,
        "chamfer_ratio": m.setting.chamfer_ratio,
        "method": method_label("ppo", None, cfg),
        "seed": int(cfg.seed),
    }
    return pd.concat([pd.DataFrame(identity, index=table.index), table], axis=1)


def summary(table: pd.DataFrame) -> pd.DataFrame:
    """One row per job and mode of :func:`episodes`' ``table``."""
    out = []
    for (_, mode), g in table.groupby(["job", "mode"], sort=False):
        cost = g["cost"].to_numpy(float)
        median = float(np.median(cost))
        reasons = g["reason"].value_counts()
        out.append(
            {
                **g.iloc[0][["job", "task", "chamfer_ratio", "method", "seed"]].to_dict(),
                "mode": mode,
                "episodes": len(g),
                "exploration_std": float(g["exploration_std"].iloc[0]),
                "success": float(g["success"].mean()),
                "reasons": ", ".join(
                    f"{r} {n}" for r, n in sorted(reasons.items(), key=lambda rn: (-rn[1], rn[0]))
                ),
                "saturated": float(g["saturated"].mean()),
                **{f"mean_{t}": float(g[t].mean()) for t in TERMS},
                "mean_J": float(cost.mean()),
                "median_J": median,
                "p99_J": float(np.percentile(cost, 99)),
                "max_J": float(cost.max()),
                "tail": float(np.mean(cost > TAIL * median)),
                "diverged": int(g["diverged"].sum()),
            }
        )
    return pd.DataFrame(out)


def study(paths, draws: int = 10) -> tuple[pd.DataFrame, list[str]]:
    """``(episodes, notes)``: :func:`episodes` of every PPO job under ``paths``, and a note
    per job left out (not PPO)."""
    tables, notes = [], []
    for job in find_jobs(paths):
        method = read_metrics(job).identity.method
        if method != "ppo":
            notes.append(f"{job.parent.name}/{job.name}: {method} is not ppo: left out")
            continue
        tables.append(episodes(job, draws))
    return (pd.concat(tables, ignore_index=True) if tables else pd.DataFrame()), notes


def main(argv: list[str] | None = None) -> None:
    prog = "mcexp exploration"
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n")[0])
    parser.add_argument("paths", nargs="+", help="sweep folders of finished PPO jobs")
    parser.add_argument("--draws", type=int, default=10, help="exploring episodes per pose")
    parser.add_argument("--out", default=None, help="write the tables and the figure")
    args = parser.parse_args(argv)
    check_out(prog, args.out)
    if args.draws < 1:
        refuse(prog, f"--draws {args.draws}: must be at least 1")
    refuse_missing(prog, args.paths)
    started = time.perf_counter()
    try:
        table, notes = study(args.paths, args.draws)
    except ValueError as err:
        refuse(prog, str(err))
    if table.empty:
        refuse(prog, f"no ppo job under {args.paths}")
    for note in notes:
        print(note)
    rows = summary(table)
    shown = ["task", "chamfer_ratio", "method", "seed", "mode", "success", "saturated"]
    shown += ["median_J", "p99_J", "max_J", "tail"]
    print(rows[shown].to_string(index=False, float_format=lambda v: f"{v:.3g}"))
    print(f"{table['job'].nunique()} jobs in {time.perf_counter() - started:.1f} s")
    if args.out:
        out = Path(args.out)
        write_csv(out / "episodes.csv", table)
        write_csv(out / "summary.csv", rows)
        with plots.stamping(made_by(shlex.join(["mcexp", "exploration", *argv]))):
            plots.save(exploration_figure(table), out / "exploration")


if __name__ == "__main__":
    main()

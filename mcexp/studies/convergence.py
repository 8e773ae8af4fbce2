"""``mcexp convergence SWEEP... --out DIR``: how many rollouts a training
needs, and what stopping earlier would have cost.

A training is deterministic: the one that stops after ``k`` updates is exactly the first ``k``
updates of a longer one, and returns the incumbent after update ``k``, which every job keeps
(``policy.npz``'s ``incumbents``).  So one finished sweep answers, for any stopping rule, how
many rollouts it would have spent and how its policy does on the job's own held-out trials,
without training again.  Per job this reports:

- the learning curve over *rollouts* (each update's own count: its new samples and the mean
  on every scenario, ``(popsize + 1) · S`` without sample reuse), and the rollouts until the
  mean policy's cost, and the incumbent's, stay within :data:`WITHIN` of their final values;
- per rule of :data:`RULES` (at most ``updates``; stop once the incumbent improved by less
  than ``tol`` over ``patience`` updates, the exploration shrunk to ``shrunk`` of its start
  and the curve not flat, :func:`mcexp.experiment.train.converged`): the update it stops at,
  the rollouts, the incumbent's cost, and the successes of its policy on the job's test
  trials, paired trial by trial with the job's own policy, in sim and in the proxy world
  (``conf/world/proxy.yaml``, the same trials as :mod:`mcexp.studies.transfer`'s): where
  every policy succeeds in sim, the proxy is the harder yardstick.

Before anything else it checks that the recorded incumbent of the job's last update is the
job's policy and that it succeeds on the same trials as ``trials.csv`` says.  A rule that
would stop later than a job ran (the job stopped by its own rule first) is marked
``exact = False`` and takes the job's end: a lower bound on its rollouts.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd

from mcexp.analysis.refusal import refuse, refuse_missing
from mcexp.experiment.config import BudgetConfig, criteria, pose_uncertainty
from mcexp.experiment.evaluate import evaluate_trials, proxy_trials, trial_poses
from mcexp.experiment.jobfolder import (
    check_out,
    find_jobs,
    read_curve,
    read_metrics,
    read_policy,
    read_trials,
    write_csv,
)
from mcexp.experiment.objective import Objective
from mcexp.experiment.replay import load_job
from mcexp.experiment.train import converged
from mcexp.sim.rollout import Simulator
from mcexp.studies.transfer import job_cfg, proxy_ranges

__all__ = [
    "FULL",
    "RULES",
    "WITHIN",
    "Rule",
    "job_curve",
    "main",
    "settle_update",
    "stop_update",
    "study",
]

WITHIN = 0.05
"""A curve has converged once it stays within this fraction of its final value."""


@dataclass(frozen=True)
class Rule:
    """A stopping rule: the budget group's ``updates``, ``tol``, ``patience`` and the
    exploration condition ``shrunk`` (1: none)."""

    name: str
    updates: int = BudgetConfig.updates
    tol: float = BudgetConfig.tol
    patience: int = BudgetConfig.patience
    shrunk: float = BudgetConfig.shrunk


FULL = Rule("full", tol=1e-3, patience=10, shrunk=0.25)
"""``conf/budget/full.yaml``: the default before this study."""

RULES = (
    FULL,
    replace(FULL, name="patience5", patience=5),
    replace(FULL, name="tol1%_patience5", tol=0.01, patience=5),
    Rule("fast"),  # conf/budget/fast.yaml, the default
    Rule("tol2%_patience5_any_sigma", tol=0.02),
    replace(FULL, name="budget40", updates=40),
    replace(FULL, name="budget30", updates=30),
    replace(FULL, name="budget20", updates=20),
)
"""The rules compared: the full budget, then ones that stop sooner (``fast``: the default).
On jobs trained with a shorter budget the longer rules are not ``exact``."""

PROG = "mcexp convergence"


def stop_update(curve: list[dict], rule: Rule) -> int | None:
    """The number of updates a training under ``rule`` runs, given the recorded ``curve``
    (the loop checks the rule before every update); None if it would run past the curve."""
    for k in range(len(curve) + 1):
        if k >= rule.updates or converged(curve[:k], rule.tol, rule.patience, rule.shrunk):
            return k
    return None


def settle_update(values: np.ndarray, within: float = WITHIN) -> int:
    """The first update (1-based) from which ``values`` stay within ``within`` of the last."""
    values = np.asarray(values, dtype=float)
    final = values[-1]
    inside = np.abs(values - final) <= within * abs(final)
    outside = np.flatnonzero(~inside)
    return int(outside[-1] + 2) if outside.size else 1


def job_curve(job: Path) -> pd.DataFrame:
    """The job's learning curve with the rollouts spent after each update (each update's own
    count: fewer where PI-BB reuses samples)."""
    curve = read_curve(job)
    curve.insert(1, "rollouts", curve["simulated"].cumsum())
    return curve


class _Tester:
    """The job's policies on its own test trials (the trials its job drew), cached by update."""

    def __init__(self, job: Path, threads: int | None):
        self.cfg, self.scene, self.dmp, self.theta, _, self.goal = load_job(job)
        self.incumbents = read_policy(job).incumbents
        self.threads = threads
        self.poses = trial_poses(
            [self.cfg.eval.seed, self.cfg.seed],
            pose_uncertainty(self.cfg),
            self.scene.params,
            self.cfg.eval.trials,
        )
        proxy = job_cfg(job, proxy_ranges())
        self.proxy_poses, self.proxy_physics, _ = proxy_trials(
            proxy, self.scene.params, self.scene.params.timestep
        )
        self._cache: dict[tuple[int, bool], np.ndarray] = {}

    def success(self, sim: Simulator, k: int, proxy: bool = False) -> np.ndarray:
        """Per-trial success ``(trials,)`` of the incumbent after update ``k`` (in sim, or
        with ``proxy`` in the proxy world)."""
        if (k, proxy) not in self._cache:
            theta = self.incumbents[k - 1].reshape(self.dmp.shape)
            poses, physics = (self.proxy_poses, self.proxy_physics) if proxy else (self.poses, None)
            test = Objective(sim, self.dmp, poses, self.goal, physics=physics)
            rows, _ = evaluate_trials(test, theta, criteria(self.cfg))
            self._cache[k, proxy] = np.array([r["success"] for r in rows], dtype=bool)
        return self._cache[k, proxy]


def _job_row(name: str, metrics, curve: pd.DataFrame) -> dict:
    """The job's columns of every row of :func:`study`: its keys, and when its curve settled."""
    spent = curve["rollouts"].to_numpy()
    mean_settles, best_settles = (settle_update(curve[c]) for c in ("mean_total", "best_total"))
    return {
        "job": name,
        "study": metrics.identity.study,
        "task": metrics.identity.task,
        "method": metrics.identity.method,
        "optimizer": metrics.identity.optimizer,
        "chamfer_ratio": metrics.setting.chamfer_ratio,
        "seed": metrics.identity.seed,
        "job_updates": len(curve),
        "mean_settles_at": mean_settles,
        "best_settles_at": best_settles,
        "mean_settles_rollouts": int(spent[mean_settles - 1]),
        "best_settles_rollouts": int(spent[best_settles - 1]),
        "job_rollouts": int(spent[-1]),
    }


def study(paths, rules=RULES, threads: int | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(per_job_rule, curves)``: one row per (job, rule), and every job's curve."""
    rows, curves = [], []
    for job in find_jobs(paths):
        curve = job_curve(job)
        name = f"{job.parent.name}/{job.name}"
        curves.append(curve.assign(job=name))
        tester = _Tester(job, threads)
        if tester.incumbents.shape[0] != len(curve):
            raise ValueError(
                f"{job}: {tester.incumbents.shape[0]} incumbents for {len(curve)} updates"
            )
        if not np.array_equal(tester.incumbents[-1], tester.theta.ravel()):
            raise ValueError(f"{job}: the last incumbent is not the job's policy")
        recorded = read_trials(job)["success"].to_numpy(dtype=bool)
        spent = curve["rollouts"].to_numpy()  # after each update
        records = curve.to_dict("records")
        with Simulator(tester.scene, nthread=threads) as sim:
            full = tester.success(sim, len(curve))
            full_proxy = tester.success(sim, len(curve), proxy=True)
            if not np.array_equal(full, recorded):
                raise ValueError(f"{job}: its policy no longer succeeds on the recorded trials")
            base = _job_row(name, read_metrics(job), curve)
            for rule in rules:
                k = stop_update(records, rule)
                exact = k is not None or len(curve) >= rule.updates
                k = len(curve) if k is None else k
                success = tester.success(sim, k)
                proxy = tester.success(sim, k, proxy=True)
                rows.append(
                    {
                        **base,
                        "rule": rule.name,
                        "updates": k,
                        "rollouts": int(spent[k - 1]) if k else 0,
                        "exact": bool(exact),
                        "best_cost": float(curve["best_total"].iloc[k - 1]),
                        "job_best_cost": float(curve["best_total"].iloc[-1]),
                        "success": int(success.sum()),
                        "job_success": int(full.sum()),
                        "gained": int((success & ~full).sum()),
                        "lost": int((~success & full).sum()),
                        "trials": len(success),
                        "success_proxy": int(proxy.sum()),
                        "job_success_proxy": int(full_proxy.sum()),
                        "gained_proxy": int((proxy & ~full_proxy).sum()),
                        "lost_proxy": int((~proxy & full_proxy).sum()),
                    }
                )
    return pd.DataFrame(rows), pd.concat(curves, ignore_index=True) if curves else pd.DataFrame()


def summary(per_job: pd.DataFrame) -> pd.DataFrame:
    """Per rule and method: successes against the jobs' own, the trials gained and lost
    (paired), the rollouts as a fraction of the jobs', how much costlier the returned policy
    is than the job's (median and max of ``J_k / J_final − 1``), and whether every row is
    exact."""
    g = per_job.assign(
        cost_increase=per_job["best_cost"] / per_job["job_best_cost"] - 1,
    ).groupby(["rule", "method"], sort=False)
    out = g.agg(
        jobs=("job", "size"),
        success=("success", "sum"),
        job_success=("job_success", "sum"),
        gained=("gained", "sum"),
        lost=("lost", "sum"),
        trials=("trials", "sum"),
        success_proxy=("success_proxy", "sum"),
        job_success_proxy=("job_success_proxy", "sum"),
        gained_proxy=("gained_proxy", "sum"),
        lost_proxy=("lost_proxy", "sum"),
        rollouts=("rollouts", "sum"),
        job_rollouts=("job_rollouts", "sum"),
        mean_updates=("updates", "mean"),
        median_cost_increase=("cost_increase", "median"),
        max_cost_increase=("cost_increase", "max"),
        exact=("exact", "all"),
    ).reset_index()
    out["rollout_fraction"] = out["rollouts"] / out["job_rollouts"]
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n")[0])
    parser.add_argument("paths", nargs="+", help="sweep folders of finished jobs")
    parser.add_argument(
        "--out", default=None, help="write convergence.csv, curves.csv, summary.csv"
    )
    args = parser.parse_args(argv)
    check_out(PROG, args.out)
    refuse_missing(PROG, args.paths)
    jobs = find_jobs(args.paths)
    old = [j for j in jobs if read_policy(j).incumbents is None]
    if not jobs or old:
        what = f"{old[0]} has no incumbents (made before jobs kept them)" if old else "no jobs"
        refuse(PROG, what)
    per_job, curves = study(args.paths)
    table = summary(per_job)
    print(table.to_string(index=False, float_format=lambda v: f"{v:.3g}"))
    settle = per_job.drop_duplicates("job")
    for (method, optimizer), g in settle.groupby(["method", "optimizer"]):
        print(
            f"{method}, {optimizer} ({len(g)} jobs): within {WITHIN:.0%} of the final cost after "
            f"{g['mean_settles_rollouts'].mean():,.0f} rollouts (mean policy), "
            f"{g['best_settles_rollouts'].mean():,.0f} (incumbent), of "
            f"{g['job_rollouts'].mean():,.0f} run (means over jobs)"
        )
    if args.out:
        out = Path(args.out)
        write_csv(out / "convergence.csv", per_job)
        write_csv(out / "curves.csv", curves)
        write_csv(out / "summary.csv", table)


if __name__ == "__main__":
    main()

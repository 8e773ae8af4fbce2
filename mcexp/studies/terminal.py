"""``mcexp terminal SWEEP... --out DIR``: which terminal cost ranks the trials as the task
judges them, measured on the validation poses of finished robust jobs.

The paper's terminal cost (Eq. Phiz, :func:`mcexp.core.costs.terminal_cost`) measures the
error at the grasp centre; :func:`mcexp.core.costs.tip_terminal_cost` measures it at every peg
tip, quadratic or saturated at the bore mouth's ``C``.  For every robust job
(``method.name == "robust"``, any cost) under the sweeps, on the validation poses of its seed
(:func:`mcexp.experiment.evaluate.validation_poses`: never the job's test trials, never a
training scenario), in the job's test world, this study simulates, in one batched rollout:

- ``straight``: the straight insertion (Θ = 0 of the job's DMP);
- ``spiral``: the spiral search (the set points of :func:`mcexp.core.spiral.spiral_for` with
  the spiral method's own rule, as :func:`mcexp.experiment.job.untrained_setup` makes them);
- ``robust[pose]`` / ``robust[tip]``: the job's trained policy, labelled with the
  ``cost.terminal`` it was trained under, and the other robust job of the same
  (task, chamfer ratio, seed) trained under the other one, where the sweeps hold it.

Each trial is judged (:func:`mcexp.sim.success.judge`) and priced by Eq. J_i
(:func:`mcexp.experiment.objective.trajectory_costs`) under each candidate terminal cost
(:data:`FORMS`): ``pose`` (Eq. Phiz), ``tip`` (the tips' quadratic), ``tip_sat`` (the tips'
saturated at ``C``), every other term as the job's config sets it.  A trial's ``total`` is
its J after :func:`~mcexp.experiment.objective.divergence_penalty` over its policy's trials
(as a training update prices a diverged rollout).

**The default-choice rule** (fixed before any Table I run under it): a cost form *passes* on
a row (task, chamfer ratio, seed) when, on its validation poses,

(a) the mean J of the trials that succeeded (pooled over every policy) is below the mean J
    of the trials that failed as ``misaligned`` (the tip stopped short of or beside its
    bore) and below the mean J of those that ``jammed``, each comparison made where both
    classes have trials; and
(b) of ``spiral`` and ``straight``, the policy with more successes has the lower mean J
    over its trials (equal successes: no requirement).

The default terminal cost is the first form in the order ``pose``, ``tip``, ``tip_sat`` that
passes on every row; where none does, the rule picks none.

**The basin**: for every pair robust[pose] / robust[tip] of a row and seed, J of each form
over the jobs' training scenarios (the scenarios :func:`mcexp.experiment.job.build` draws for
the seed, in the training world) along the straight line ``Θ(a) = (1 − a) Θ_pose + a Θ_tip``,
``a = 0, 0.1, …, 1``, and the successes on the validation poses at each ``a``.

Writes ``terminal.csv`` (one row per row, policy, validation trial and form), ``rule.csv``
(one row per form and row), ``basin.csv``, and the figures ``decomposition.png``/``.svg``
(:func:`mcexp.analysis.plots.terminal.decomposition`) and ``basin.png``/``.svg``
(:func:`mcexp.analysis.plots.terminal.basin_figure`).
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from mcexp.analysis import plots
from mcexp.analysis.plots.terminal import (
    FORMS,
    TERMS,
    basin_figure,
    decomposition,
    outcome_class,
)
from mcexp.analysis.refusal import refuse, refuse_missing
from mcexp.analysis.stats import ALPHA, mcnemar
from mcexp.core.costs import CostParams
from mcexp.core.spiral import SetPoints, SpiralRule, spiral_for, spiral_setpoints
from mcexp.experiment.config import cost_params, criteria, pose_uncertainty, scene_params
from mcexp.experiment.evaluate import VALIDATION_TRIALS, validation_poses
from mcexp.experiment.job import build
from mcexp.experiment.jobfolder import (
    check_out,
    find_jobs,
    read_config,
    read_metrics,
    read_policy,
    write_csv,
)
from mcexp.experiment.objective import Objective, divergence_penalty, trajectory_costs
from mcexp.experiment.provenance import made_by
from mcexp.experiment.replay import load_job
from mcexp.sim.rollout import Simulator
from mcexp.sim.success import judge

__all__ = [
    "BASIN_COLUMNS",
    "BASIN_STEPS",
    "FORMS",
    "FORM_COSTS",
    "KEYS",
    "RULE_POLICIES",
    "basin",
    "default_form",
    "first_rule",
    "first_rule_view",
    "form_params",
    "main",
    "policy_label",
    "read",
    "robust_rows",
    "row_trials",
    "rule",
    "rule_view",
    "study",
]

FORM_COSTS = {"pose": ("pose", False), "tip": ("tip", False), "tip_sat": ("tip", True)}
"""Each form of :data:`FORMS` as ``(cost.terminal, cost.saturate)``."""
BASIN_STEPS = np.round(np.linspace(0.0, 1.0, 11), 10)
"""The ``a`` of the basin's line ``Θ(a) = (1 − a) Θ_pose + a Θ_tip``."""
KEYS = ["task", "chamfer_ratio", "seed"]
"""What makes a row of the study: a Table I cell and a training seed."""
BASIN_COLUMNS = [*KEYS, "a", "form", "J", *TERMS, "diverged", "successes", "trials"]
"""The columns of ``basin.csv`` (written with them where no pair is found)."""
TWO = ("straight", "spiral")
"""The two training-free policies whose ranking the rule's (b) checks."""


def form_params(cfg, form: str) -> CostParams:
    """Eq. J_i's parameters of the job config ``cfg`` with the terminal cost of ``form``
    (:func:`~mcexp.experiment.config.cost_params` on a copy with ``cost.terminal`` and
    ``cost.saturate`` set)."""
    terminal, saturate = FORM_COSTS[form]
    copy = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
    copy.cost.terminal, copy.cost.saturate = terminal, saturate
    return cost_params(copy)


def policy_label(cfg) -> str:
    """``robust[pose]`` or ``robust[tip]`` (saturated or not): the terminal cost a robust job
    trained under (a config from before ``cost.terminal`` existed: the paper's, ``pose``)."""
    return f"robust[{OmegaConf.select(cfg, 'cost.terminal', default='pose')}]"


def robust_rows(paths) -> tuple[dict[tuple, dict[str, Path]], list[str]]:
    """``(rows, notes)``: the robust jobs under ``paths`` by row ``(task, chamfer_ratio,
    seed)``, each row's jobs keyed by :func:`policy_label` (``pose`` first); a second job of
    a row with the same label is left out, with a note."""
    rows: dict[tuple, dict[str, Path]] = {}
    notes = []
    for job in find_jobs(paths):
        m = read_metrics(job)
        if m.identity.method != "robust":
            continue
        key = (m.identity.task, round(float(m.setting.chamfer_ratio), 9), int(m.identity.seed))
        label = policy_label(read_config(job))
        here = rows.setdefault(key, {})
        if label in here:
            notes.append(
                f"{job.parent.name}/{job.name}: a second {label} of {key[0]} "
                f"{key[1]:g} seed {key[2]} (kept {here[label].parent.name}/{here[label].name})"
            )
            continue
        here[label] = job
    order = {f"robust[{t}]": i for i, t in enumerate(("pose", "tip"))}
    return {
        k: dict(sorted(v.items(), key=lambda kv: order.get(kv[0], 9))) for k, v in rows.items()
    }, notes


def _same_policy(first, other, job: Path) -> None:
    """Refuse a second robust job whose scene, DMP or goal differs from the first's: its
    policy would not run on the same rollouts."""
    (_, scene0, dmp0, _, _, goal0), (_, scene1, dmp1, _, _, goal1) = first, other
    if scene1.params != scene0.params:
        raise ValueError(f"{job}: its test world differs from its row's other robust job's")
    if dmp1.shape != dmp0.shape or dmp1.n_steps != dmp0.n_steps or dmp1.dt != dmp0.dt:
        raise ValueError(f"{job}: its DMP differs from its row's other robust job's")
    if not np.allclose(goal1, goal0, atol=1e-12):
        raise ValueError(f"{job}: its goal differs from its row's other robust job's")


def _spiral(cfg, dmp, u0: np.ndarray, goal: np.ndarray) -> SetPoints:
    """The spiral search's set points for the job config ``cfg`` (the spiral method's own
    rule, the training world's geometry, the DMP's times), as ``untrained_setup`` makes
    them."""
    spiral = spiral_for(SpiralRule(), pose_uncertainty(cfg), scene_params(cfg))
    return SetPoints(spiral_setpoints(spiral, u0, goal, dmp.times), dmp.dt, dmp.n_basis)


def _priced(traj, thetas, targets, sim, cfg, every: int, groups: int) -> dict:
    """Each form's components ``(groups · n,)`` of the batch, ``total`` after the divergence
    penalty within each of ``groups`` equal blocks (a policy's trials)."""
    out = {}
    diverged = traj.diverged.reshape(groups, -1)
    for form in FORMS:
        comps = trajectory_costs(traj, thetas, targets, sim, form_params(cfg, form), every=every)
        total = comps["total"].reshape(groups, -1)
        comps["total"] = np.concatenate(
            [divergence_penalty(t, d) for t, d in zip(total, diverged, strict=True)]
        )
        out[form] = comps
    return out


def row_trials(
    jobs: dict[str, Path], trials: int = VALIDATION_TRIALS, threads: int | None = None
) -> pd.DataFrame:
    """One row's table: ``straight``, ``spiral`` and each robust job of ``jobs`` (label →
    folder, :func:`robust_rows`) on the validation poses of the row's seed, in the first
    job's test world, all in one batched rollout; per policy, trial and form the outcome
    and every cost component (see the module docstring)."""
    loaded = {label: load_job(job) for label, job in jobs.items()}
    first_label = next(iter(loaded))
    cfg, scene, dmp, _, u0, goal = loaded[first_label]
    for label, other in loaded.items():
        _same_policy(loaded[first_label], other, jobs[label])
    poses = validation_poses(int(cfg.seed), pose_uncertainty(cfg), scene.params, trials)
    m = read_metrics(jobs[first_label])
    with Simulator(scene, nthread=threads) as sim:
        if not np.allclose(sim.u0.ravel(), u0, atol=1e-12):
            raise ValueError(
                f"{jobs[first_label]}: the settled start differs from the recorded one"
            )
        objective = Objective(sim, dmp, poses, goal)
        zero = np.zeros(dmp.shape)
        spiral = Objective(sim, _spiral(cfg, dmp, sim.u0.ravel(), goal), poses, goal)
        policies = {
            "straight": (objective.controls(zero[None])[0], zero, ""),
            "spiral": (spiral.controls(zero[None])[0], zero, ""),
        }
        for label, (_, _, dmp_j, theta, _, goal_j) in loaded.items():
            o = Objective(sim, dmp_j, poses, goal_j)
            job = jobs[label]
            policies[label] = (o.controls(theta[None])[0], theta, f"{job.parent.name}/{job.name}")
        names = list(policies)
        n, p = len(poses), len(names)
        controls = np.stack([policies[k][0] for k in names])
        traj = sim.rollout(np.repeat(controls, n, axis=0), np.tile(poses, (p, 1)))
        thetas = np.repeat(np.stack([policies[k][1] for k in names]), n, axis=0)
        targets = np.tile(objective.targets, (p, 1))
        priced = _priced(traj, thetas, targets, sim, cfg, objective.substeps, p)
    return _row_table(m, scene, cfg, traj, priced, poses, names, [policies[k][2] for k in names])


def _row_table(m, scene, cfg, traj, priced, poses, names, jobs) -> pd.DataFrame:
    """:func:`row_trials`' table from its batched rollout ``traj`` of the policies ``names``
    (``jobs`` their folders) on ``poses``, priced per form (``priced``)."""
    n, p = len(poses), len(names)
    outcome = judge(traj, scene.params, criteria(cfg))
    estimate = scene.nominal_pose()
    z_end = traj.z[:, -1]
    base = pd.DataFrame(
        {
            "task": m.identity.task,
            "chamfer_ratio": float(m.setting.chamfer_ratio),
            "seed": int(m.identity.seed),
            "policy": np.repeat(names, n),
            "job": np.repeat(jobs, n),
            "trial": np.tile(np.arange(n), p),
            "dx_mm": np.tile((poses[:, 0] - estimate[0]) * 1e3, p),
            "dy_mm": np.tile((poses[:, 1] - estimate[1]) * 1e3, p),
            "dtheta_deg": np.tile(np.rad2deg(poses[:, 2] - estimate[2]), p),
            "success": outcome.success,
            "reason": outcome.reason,
            "outcome": outcome_class(outcome.reason),
            "diverged": traj.diverged,
            "z_x": z_end[:, 0],
            "z_y": z_end[:, 1],
            "z_theta": z_end[:, 2],
        }
    )
    parts = [
        base.assign(form=form, **{c: priced[form][c] for c in ("total", *TERMS)}) for form in FORMS
    ]
    return pd.concat(parts, ignore_index=True)


def basin(
    pose_job: Path,
    tip_job: Path,
    steps=BASIN_STEPS,
    trials: int = VALIDATION_TRIALS,
    threads: int | None = None,
) -> pd.DataFrame:
    """J of each form along ``Θ(a) = (1 − a) Θ_pose + a Θ_tip`` (``a`` in ``steps``) over the
    pair's training scenarios (``build``'s for the seed, training world; the weighted mean of
    Eq. eq:cost after the divergence penalty, as ``Objective.evaluate`` prices one Θ), and the
    successes on the validation poses of the seed (test world) at each ``a``."""
    first, other = load_job(pose_job), load_job(tip_job)
    _same_policy(first, other, Path(tip_job))
    cfg, test_scene, dmp, theta_p, _, goal = first
    theta_t = other[3]
    a = np.asarray(steps, dtype=float)
    thetas = (1 - a)[:, None, None] * theta_p + a[:, None, None] * theta_t
    setup = build(cfg, scene_params(cfg))
    for job in (pose_job, tip_job):
        recorded = read_policy(job).scenario_poses
        if recorded is not None and not np.allclose(recorded, setup.poses, atol=1e-12):
            raise ValueError(f"{job}: its training scenarios differ from its seed's")
    rows = []
    with Simulator(setup.scene, nthread=threads) as sim:
        objective = Objective(sim, dmp, setup.poses, goal)
        traj = objective.simulate(thetas)
        s = len(setup.poses)
        targets = np.tile(objective.targets, (len(a), 1))
        priced = _priced(
            traj, np.repeat(thetas, s, axis=0), targets, sim, cfg, objective.substeps, len(a)
        )
    poses = validation_poses(int(cfg.seed), pose_uncertainty(cfg), test_scene.params, trials)
    with Simulator(test_scene, nthread=threads) as sim:
        val = Objective(sim, dmp, poses, goal).simulate(thetas)
    ok = judge(val, test_scene.params, criteria(cfg)).success.reshape(len(a), len(poses))
    m = read_metrics(pose_job)
    diverged = traj.diverged.reshape(len(a), s).sum(axis=1)
    for form in FORMS:
        mean = {
            c: priced[form][c].reshape(len(a), s) @ objective.weights for c in ("total", *TERMS)
        }
        for i, ai in enumerate(a):
            rows.append(
                {
                    "task": m.identity.task,
                    "chamfer_ratio": float(m.setting.chamfer_ratio),
                    "seed": int(m.identity.seed),
                    "a": float(ai),
                    "form": form,
                    "J": float(mean["total"][i]),
                    **{c: float(mean[c][i]) for c in TERMS},
                    "diverged": int(diverged[i]),
                    "successes": int(ok[i].sum()),
                    "trials": len(poses),
                }
            )
    return pd.DataFrame(rows, columns=BASIN_COLUMNS)


def _mean(values: pd.Series) -> float:
    return float(values.mean()) if len(values) else float("nan")


def first_rule(table: pd.DataFrame) -> pd.DataFrame:
    """The first version of the default-choice rule (trial classes; see the module docstring)
    on ``table`` (``terminal.csv``'s columns ``task``,
    ``chamfer_ratio``, ``seed``, ``form``, ``policy``, ``success``, ``reason``, ``total``): one
    row per form and row with the means it compares, ``a_pass``, ``b_pass`` and ``passes``
    (see the module docstring)."""
    out = []
    for (task, ratio, seed, form), g in table.groupby([*KEYS, "form"], sort=False):
        ok = g["success"].astype(bool)
        j_success = _mean(g.loc[ok, "total"])
        j_mis = _mean(g.loc[g["reason"] == "misaligned", "total"])
        j_jam = _mean(g.loc[g["reason"] == "jammed", "total"])
        a_pass = all(np.isnan(j_success) or np.isnan(j) or j_success < j for j in (j_mis, j_jam))
        wins = {p: int(g.loc[g["policy"] == p, "success"].astype(bool).sum()) for p in TWO}
        cost = {p: _mean(g.loc[g["policy"] == p, "total"]) for p in TWO}
        if wins["spiral"] == wins["straight"]:
            b_pass = True
        else:
            better, worse = sorted(TWO, key=wins.__getitem__, reverse=True)
            b_pass = bool(cost[better] < cost[worse])
        out.append(
            {
                "task": task,
                "chamfer_ratio": ratio,
                "seed": seed,
                "form": form,
                "n_success": int(ok.sum()),
                "n_misaligned": int((g["reason"] == "misaligned").sum()),
                "n_jammed": int((g["reason"] == "jammed").sum()),
                "J_success": j_success,
                "J_misaligned": j_mis,
                "J_jammed": j_jam,
                "a_pass": bool(a_pass),
                "straight_successes": wins["straight"],
                "spiral_successes": wins["spiral"],
                "J_straight": cost["straight"],
                "J_spiral": cost["spiral"],
                "b_pass": b_pass,
                "passes": bool(a_pass and b_pass),
            }
        )
    return pd.DataFrame(out)


RULE_POLICIES = ("straight", "spiral", "robust[pose]")
"""The policies the rule ranks: every one of them exists before any policy is trained under a
new cost (the training-free two and the robust DMP of the paper's literal cost)."""


def rule(table: pd.DataFrame, alpha: float = ALPHA) -> pd.DataFrame:
    """The default-choice rule on ``table`` (``terminal.csv``'s columns): one row per Table I
    row (task, chamfer ratio; seeds pooled), form and pair of :data:`RULE_POLICIES`, with
    each policy's successes and mean J over the row's validation trials, the exact McNemar p
    of the pair on its paired trials, whether the judge separates them (``p < alpha``) and,
    where it does, whether the form gives the one that succeeds more often the lower mean J
    (``ranked``); ``passes`` is the row's verdict, the same on each of its pairs."""
    table = table[table["policy"].isin(RULE_POLICIES)]
    out = []
    for (task, ratio, form), g in table.groupby(["task", "chamfer_ratio", "form"], sort=False):
        have = [q for q in RULE_POLICIES if (g["policy"] == q).any()]
        per = {
            q: g[g["policy"] == q].sort_values(["seed", "trial"]).reset_index(drop=True)
            for q in have
        }
        rows = []
        for i, first in enumerate(have):
            for second in have[i + 1 :]:
                a, b = per[first], per[second]
                if not (a[["seed", "trial"]].to_numpy() == b[["seed", "trial"]].to_numpy()).all():
                    raise ValueError(f"{task} {ratio:g}: {first} and {second} are not paired")
                ok_a, ok_b = a["success"].astype(bool), b["success"].astype(bool)
                gains, losses = int((ok_a & ~ok_b).sum()), int((~ok_a & ok_b).sum())
                p = mcnemar(gains, losses)
                j_a, j_b = float(a["total"].mean()), float(b["total"].mean())
                separated = bool(p < alpha)
                better_is_cheaper = (j_a < j_b) if ok_a.sum() > ok_b.sum() else (j_b < j_a)
                rows.append(
                    {
                        "task": task,
                        "chamfer_ratio": ratio,
                        "form": form,
                        "first": first,
                        "second": second,
                        "seeds": int(a["seed"].nunique()),
                        "trials": len(a),
                        "successes_first": int(ok_a.sum()),
                        "successes_second": int(ok_b.sum()),
                        "p": p,
                        "J_first": j_a,
                        "J_second": j_b,
                        "separated": separated,
                        "ranked": bool(better_is_cheaper) if separated else True,
                    }
                )
        verdict = all(r["ranked"] for r in rows)
        out += [{**r, "passes": verdict} for r in rows]
    return pd.DataFrame(out)


def default_form(rules: pd.DataFrame) -> str | None:
    """The first form of :data:`FORMS` that passes on every row of ``rules`` (:func:`rule`'s
    table), or None where none does."""
    for form in FORMS:
        here = rules[rules["form"] == form]
        if len(here) and here["passes"].all():
            return form
    return None


def rule_view(rules: pd.DataFrame) -> pd.DataFrame:
    """The rule's table as it is printed: a row per Table I row, a column per form, ``pass``
    or ``fails: A > B`` naming each separated pair the form ranks against the judge (A the
    policy that succeeds more often, priced higher)."""

    def word(g) -> str:
        wrong = g[~g["ranked"]]
        if not len(wrong):
            return "pass"
        pairs = []
        for _, r in wrong.iterrows():
            more, less = (
                (r["first"], r["second"])
                if r["successes_first"] > r["successes_second"]
                else (r["second"], r["first"])
            )
            pairs.append(f"{more} > {less}")
        return "fails: " + ", ".join(pairs)

    keys = ["task", "chamfer_ratio"]
    verdicts = rules.groupby([*keys, "form"], sort=False).apply(word, include_groups=False)
    view = (
        verdicts.rename("verdict").reset_index().pivot(index=keys, columns="form", values="verdict")
    )
    return view[[f for f in FORMS if f in view]].reset_index().rename_axis(columns=None)


def first_rule_view(rules: pd.DataFrame) -> pd.DataFrame:
    """:func:`first_rule`'s table as it is printed: a row per (task, chamfer ratio, seed), a
    column per form, ``pass`` or ``fails (a)``/``(b)``/``(a, b)``."""

    def word(r) -> str:
        failed = [c for c, ok in (("a", r["a_pass"]), ("b", r["b_pass"])) if not ok]
        return "pass" if not failed else f"fails ({', '.join(failed)})"

    shown = rules.assign(verdict=rules.apply(word, axis=1))
    view = shown.pivot_table(index=KEYS, columns="form", values="verdict", aggfunc="first")
    return view[[f for f in FORMS if f in view]].reset_index().rename_axis(columns=None)


def study(
    paths, trials: int = VALIDATION_TRIALS, threads: int | None = None
) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame, list[str]]:
    """``(terminal, rules, basins, notes)`` of the robust jobs under ``paths`` (see the
    module docstring); empty tables where there is none."""
    rows, notes = robust_rows(paths)
    tables, basins = [], []
    for jobs in rows.values():
        tables.append(row_trials(jobs, trials, threads))
        if {"robust[pose]", "robust[tip]"} <= set(jobs):
            basins.append(
                basin(jobs["robust[pose]"], jobs["robust[tip]"], BASIN_STEPS, trials, threads)
            )
    table = pd.concat(tables, ignore_index=True) if tables else pd.DataFrame()
    basins_ = (
        pd.concat(basins, ignore_index=True) if basins else pd.DataFrame(columns=BASIN_COLUMNS)
    )
    return table, rule(table) if len(table) else pd.DataFrame(), basins_, notes


def read(folder) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """``(terminal, rules, basins)`` as :func:`main` wrote them into ``folder``."""
    folder = Path(folder)
    return tuple(pd.read_csv(folder / f"{name}.csv") for name in ("terminal", "rule", "basin"))


def main(argv: list[str] | None = None) -> None:
    prog = "mcexp terminal"
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n")[0])
    parser.add_argument("paths", nargs="+", help="sweep folders of finished jobs")
    parser.add_argument(
        "--out",
        required=True,
        help="write terminal.csv, rule.csv, basin.csv and the figures decomposition, basin",
    )
    parser.add_argument(
        "--trials", type=int, default=VALIDATION_TRIALS, help="validation poses per row"
    )
    args = parser.parse_args(argv)
    check_out(prog, args.out)

    refuse_missing(prog, args.paths)
    if args.trials < 1:
        refuse(prog, f"--trials {args.trials}: at least 1")
    started = time.perf_counter()
    try:
        table, rules, basins, notes = study(args.paths, args.trials)
    except ValueError as err:
        refuse(prog, str(err))
    if table.empty:
        refuse(prog, f"no robust job under {', '.join(args.paths)}")
    for note in notes:
        print(note)
    print(rule_view(rules).to_string(index=False))
    pick = default_form(rules)
    print(
        f"default terminal cost by the rule: {pick}"
        if pick
        else f"no form passes on every row: the rule picks none of {', '.join(FORMS)}"
    )
    rows = table[KEYS].drop_duplicates()
    print(
        f"{len(rows)} rows, {len(basins) // max(1, len(FORMS) * len(BASIN_STEPS))} basins in "
        f"{time.perf_counter() - started:.1f} s"
    )
    out = Path(args.out)
    write_csv(out / "terminal.csv", table)
    write_csv(out / "rule.csv", rules)
    write_csv(out / "basin.csv", basins)
    with plots.stamping(made_by(shlex.join(["mcexp", "terminal", *argv]))):
        plots.save(decomposition(table), out / "decomposition")
        plots.save(basin_figure(basins), out / "basin")


if __name__ == "__main__":
    main()

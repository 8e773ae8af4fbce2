"""``mcexp baselines RESULTS... --out DIR``: every method beside the robust DMP on Table I's
rows, on the same held-out trials.

A method's job of a training seed is tested on the 20 held-out trials of ``(eval.seed,
seed)``, whatever the method: the straight insertion, the spiral search, the base DMP, the
robust DMP (the reference, PI-BB), the robust DMP with domain randomisation, a
reinforcement-learning policy (``ppo ×1``, ``ppo ×10``: ``rl.budget``, its physics-step
budget as a multiple of a robust DMP job's; ``ppo ×1 (10 Hz)`` acting at 10 Hz, each action
held for ``rl.hold=10`` of the policy's 10 ms intervals; ``ppo_dr ×1`` trained in the proxy
world, as ``robust_dr``) and the robust DMP trained by CMA-ES.  So every
method is paired with the robust DMP trial by trial, seed by seed: the pairs are checked by
the trials' hole offsets (a pair whose offsets differ is refused, one line naming the trial),
and pooled over the seeds both have (3 × 20 trials on a full Table I row).

Per Table I row and method the table gives the successes, the exact McNemar test of the
method against the robust DMP (``gains``: trials the robust DMP inserts and the method does
not; ``losses`` the reverse), a verdict (``robust ahead`` or ``robust behind`` only at
``p < 0.05``, otherwise ``level``), the physics steps a job simulated (its rollouts, training
and test, times :func:`steps_per_rollout`), its wall time, and the paper's count of 20 where
the paper has one (its base and robust rows, :mod:`mcexp.core.paper`).  A method without job
folders among the results given is left out, with a note.  With ``--out`` it also writes
how early the pads' measurements tell the trials that fail (:mod:`mcexp.analysis.feedback`).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from mcexp.analysis import feedback
from mcexp.analysis.refusal import refuse, refuse_missing
from mcexp.analysis.stats import ALPHA, pooled_discordant
from mcexp.core import paper
from mcexp.experiment.jobfolder import (
    check_out,
    find_jobs,
    read_config,
    read_metrics,
    read_trials,
    write_csv,
)

__all__ = [
    "METHODS",
    "PAPER_COST",
    "REFERENCE",
    "PairingError",
    "baselines",
    "check_pairing",
    "costs",
    "job_table",
    "main",
    "markdown",
    "method_label",
    "pivot",
    "steps_per_rollout",
    "verdict",
    "verdict_lines",
    "verdict_text",
    "view",
]

REFERENCE = "robust"
"""The method every other is tested against: the robust DMP trained by PI-BB."""
METHODS = (
    "straight",
    "spiral",
    "base",
    "robust",
    "robust (paper Φ)",
    "robust_dr",
    "ppo ×1",
    "ppo ×1 (10 Hz)",
    "ppo ×10",
    "ppo_dr ×1",
    "ppo ×1 (paper Φ)",
)
"""The methods the table looks for, in its order (others found are listed after them)."""
POSE = ("dx_mm", "dy_mm", "dtheta_deg")
"""A trial's hole offset from the estimate (trials.csv): what pairs two methods' trials."""
POSE_ATOL = 1e-6
"""Two trials with offsets this close (mm, mm, deg) are the same trial."""


class PairingError(ValueError):
    """Two jobs to be paired were not tested on the same trials."""


def steps_per_rollout(duration: float, dt: float, timestep: float) -> int:
    """Physics steps of one rollout: the policy's ``round(duration / dt)`` set points after
    the start (``u(t_1) … u(T)``), each held ``dt / timestep`` physics steps (what
    :meth:`mcexp.experiment.objective.Objective.controls` simulates)."""
    ratio = dt / timestep
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ValueError(f"policy.dt={dt}: must be a whole multiple of physics.timestep={timestep}")
    return round(duration / dt) * round(ratio)


PAPER_COST = " (paper Φ)"
"""The suffix of a trained method's label where its cost's terminal term is the paper's
Eq. Phiz (``cost.terminal=pose``, ``cost=paper``; job folders from before the key existed
were all trained so) rather than the tips' (``cost=tip``, the default)."""


def method_label(method: str, optimizer: str | None, config) -> str:
    """How the table names a job's method: ``ppo ×B`` by ``rl.budget`` (``ppo_dr ×B``
    where it trained in the proxy world; ``ppo ×B (F Hz)`` where it acted at F Hz, an action
    held for ``rl.hold`` > 1 of the policy's ``policy.dt`` intervals), ``<method> (CMA-ES)``
    for a DMP trained by CMA-ES, the method's name otherwise; a trained method whose cost was
    the paper's literal one carries :data:`PAPER_COST`."""
    trained = method not in ("straight", "spiral")
    suffix = PAPER_COST if trained and _terminal(config) == "pose" else ""
    if method == "ppo":
        rl = config.get("rl", {})
        budget, hold = rl.get("budget"), int(rl.get("hold", 1))  # 1 before the key existed
        name = "ppo_dr" if str(config.get("world", {}).get("name", "sim")) == "proxy" else "ppo"
        if hold != 1:
            suffix = f" ({1 / (float(config['policy']['dt']) * hold):.6g} Hz)" + suffix
        return (f"{name} ×{float(budget):g}" if budget is not None else name) + suffix
    if optimizer == "cmaes":
        return f"{method} (CMA-ES){suffix}"
    return method + suffix


def _terminal(config) -> str:
    """Where a job's terminal cost measured (``pose`` where its config predates the key)."""
    return str((config.get("cost") or {}).get("terminal", "pose"))


def _row(task: str, ratio) -> tuple[str, float] | None:
    """The Table I row ``(task, ratio)`` of a job, or None where it is on none."""
    if ratio is None or (isinstance(ratio, float) and math.isnan(ratio)):
        return None
    key = (task, round(float(ratio), 3))
    return key if key in paper.TABLE1 else None


def job_table(paths) -> tuple[pd.DataFrame, list[str]]:
    """``(jobs, notes)``: one row per finished job on a Table I row under ``paths`` (its row,
    method label, seed, successes, rollouts, physics steps, wall time, folder), and a note for
    the jobs left out (off Table I's rows).  ValueError where two jobs share a row, method
    and seed."""
    rows, off = [], 0
    for job in find_jobs(paths):
        m, cfg = read_metrics(job), read_config(job)
        key = _row(m.identity.task, m.setting.chamfer_ratio)
        if key is None:
            off += 1
            continue
        steps = steps_per_rollout(cfg.policy.duration, cfg.policy.dt, cfg.physics.timestep)
        rollouts = m.training.rollouts_simulated
        rows.append(
            {
                "task": key[0],
                "chamfer_ratio": key[1],
                "method": method_label(m.identity.method, m.identity.optimizer, cfg),
                "seed": int(m.identity.seed),
                "success": int(m.evaluation.success),
                "trials": int(m.evaluation.trials),
                "rollouts_simulated": rollouts,
                "steps_per_rollout": steps,
                "physics_steps": None if rollouts is None else int(rollouts) * steps,
                "wall_s": m.run.wall_s,
                "path": str(job),
            }
        )
    notes = [f"{off} job(s) not on a Table I row: left out"] if off else []
    jobs = pd.DataFrame(rows)
    if jobs.empty:
        return jobs, notes
    key = ["task", "chamfer_ratio", "method", "seed"]
    twice = jobs[jobs.duplicated(key, keep=False)]
    if not twice.empty:
        first = twice.iloc[0]
        same = twice[(twice[key] == first[key]).all(axis=1)]["path"]
        raise ValueError(
            f"several jobs for {first['task']} {first['chamfer_ratio']:g} {first['method']} "
            f"seed {first['seed']}: {', '.join(same)}; give one sweep per method and row"
        )
    return jobs, notes


def check_pairing(first: pd.DataFrame, second: pd.DataFrame, what: str) -> None:
    """Refuse (:class:`PairingError`, one line) two trials tables that are not the same
    trials: other trial indices, or a trial whose hole offset differs; ``what`` names the
    pair in the message."""
    a, b = first.set_index("trial"), second.set_index("trial")
    if sorted(a.index) != sorted(b.index):
        raise PairingError(
            f"{what}: trials {sorted(a.index)} against {sorted(b.index)}: not the same trials"
        )
    columns = [c for c in POSE if c in a and c in b]
    if not columns:
        raise PairingError(f"{what}: no hole offsets ({', '.join(POSE)}) to pair the trials on")
    diff = (a[columns] - b.loc[a.index, columns]).abs().max(axis=1)
    if (diff > POSE_ATOL).any():
        trial = diff.idxmax()

        def shown(t):
            return ", ".join(f"{v:.4g}" for v in t.loc[trial, columns])

        raise PairingError(
            f"{what}: trial {trial} has hole offset ({shown(a)}) against ({shown(b)}) "
            f"({', '.join(columns)}): not the same trials; pairing needs both jobs tested "
            "with the same eval.seed, seed and pose error"
        )


def verdict(gains: int, losses: int, p: float, alpha: float = ALPHA) -> str:
    """``robust ahead`` (more trials gained than lost) or ``robust behind`` where the exact
    McNemar ``p`` is below ``alpha``, ``level`` otherwise."""
    if not p < alpha:
        return "level"
    return "robust ahead" if gains > losses else "robust behind"


def _paired(cell: pd.DataFrame, ref: pd.DataFrame, trials: dict) -> dict:
    """The method's jobs of one row (``cell``) against the robust DMP's (``ref``), pooled over
    the seeds both have: ``paired_seeds``, ``paired_trials``, ``gains``, ``losses``, ``p``."""
    row = f"{cell['task'].iloc[0]} {cell['chamfer_ratio'].iloc[0]:g}"
    method = cell["method"].iloc[0]
    for seed in sorted(set(cell["seed"]) & set(ref["seed"])):
        check_pairing(
            trials[cell.loc[cell["seed"] == seed, "path"].iloc[0]],
            trials[ref.loc[ref["seed"] == seed, "path"].iloc[0]],
            f"{row} seed {seed}: {method} and {REFERENCE}",
        )
    pooled = pooled_discordant(
        {s: trials[p] for s, p in zip(cell["seed"], cell["path"], strict=True)},
        {s: trials[p] for s, p in zip(ref["seed"], ref["path"], strict=True)},
        names=(method, REFERENCE),
    )
    return {
        "paired_seeds": pooled["paired_seeds"],
        "paired_trials": pooled["paired_trials"],
        "gains": pooled["b"],
        "losses": pooled["c"],
        "p": pooled["p"],
    }


def _coverage(table: pd.DataFrame) -> list[str]:
    """A note per method missing from some of the Table I rows that the table has."""
    rows = list(dict.fromkeys(zip(table["task"], table["chamfer_ratio"], strict=True)))
    notes = []
    for method in _order(table["method"]):
        has = table[table["method"] == method]
        present = set(zip(has["task"], has["chamfer_ratio"], strict=True))
        lacking = [r for r in rows if r not in present]
        if lacking:
            where = ", ".join(f"{t} {r:g}" for t, r in lacking)
            notes.append(f"{method}: no jobs on {where}: left out there")
    return notes


def _order(methods) -> list[str]:
    found = set(methods)
    return [m for m in METHODS if m in found] + sorted(found - set(METHODS))


def baselines(paths) -> tuple[pd.DataFrame, pd.DataFrame, list[str]]:
    """``(table, jobs, notes)``: one row per Table I row and method (successes pooled over
    seeds, the McNemar test against the robust DMP on the paired trials, the verdict, the
    physics steps and wall time per job, the paper's count of 20), the jobs table
    (:func:`job_table`), and the notes (methods left out, unpaired seeds)."""
    jobs, notes = job_table(paths)
    if jobs.empty:
        return pd.DataFrame(), jobs, notes
    notes += [
        f"{m}: no job folders among the results given: left out"
        for m in METHODS
        if m not in set(jobs["method"])
    ]
    trials = {p: read_trials(p) for p in jobs["path"]}
    rows = []
    for task, ratio in paper.TABLE1_ROWS:
        here = jobs[(jobs["task"] == task) & (jobs["chamfer_ratio"] == round(ratio, 3))]
        ref = here[here["method"] == REFERENCE]
        for method in _order(here["method"]):
            cell = here[here["method"] == method]
            row = {
                "task": task,
                "chamfer_ratio": ratio,
                "method": method,
                "seeds": len(cell),
                "success": int(cell["success"].sum()),
                "trials": int(cell["trials"].sum()),
                "physics_steps_per_job": cell["physics_steps"].mean(),
                "wall_s_per_job": cell["wall_s"].mean(),
                "paper_of_20": paper.successes(task, ratio, method),
            }
            if method == REFERENCE:
                row.update(verdict="reference")
            elif ref.empty:
                row.update(verdict="no robust DMP on this row")
                notes.append(f"{task} {ratio:g}: no robust DMP job: {method} not tested")
            else:
                row.update(_paired(cell, ref, trials))
                row["verdict"] = verdict(row["gains"], row["losses"], row["p"])
                alone = sorted(set(cell["seed"]) - set(ref["seed"]))
                if alone:
                    notes.append(
                        f"{task} {ratio:g} {method}: seed(s) {alone} have no robust DMP job: "
                        "counted, not paired"
                    )
            rows.append(row)
    table = pd.DataFrame(rows)
    notes += _coverage(table)
    columns = ["paired_seeds", "paired_trials", "gains", "losses", "p"]
    for c in columns:
        if c not in table:
            table[c] = np.nan
    return table, jobs, notes


def _p(p) -> str:
    return "–" if pd.isna(p) else f"{p:.2g}" if p < 0.01 else f"{p:.2f}"


def verdict_text(row) -> str:
    """A row's verdict with its p in words: ``robust ahead (p = 0.003)``, ``level (p = 0.41,
    not below 0.05)``."""
    if row["verdict"] in ("robust ahead", "robust behind"):
        return f"{row['verdict']} (p = {_p(row['p'])})"
    if row["verdict"] == "level":
        return f"level (p = {_p(row['p'])}, not below {ALPHA:g})"
    return str(row["verdict"])


def view(table: pd.DataFrame) -> pd.DataFrame:
    """The table as printed: one text cell per column."""

    def count(v, fmt="{:,.0f}"):
        return "–" if pd.isna(v) else fmt.format(v)

    return pd.DataFrame(
        {
            "row": [
                f"{t} {r:g}" for t, r in zip(table["task"], table["chamfer_ratio"], strict=True)
            ],
            "method": table["method"],
            "successes": [
                f"{k}/{n}" for k, n in zip(table["success"], table["trials"], strict=True)
            ],
            "seeds": table["seeds"],
            "robust gains:losses": [
                "–" if pd.isna(g) else f"{int(g)}:{int(c)}"
                for g, c in zip(table["gains"], table["losses"], strict=True)
            ],
            "verdict": [verdict_text(r) for _, r in table.iterrows()],
            "physics steps per job": [count(v) for v in table["physics_steps_per_job"]],
            "wall s per job": [count(v, "{:.1f}") for v in table["wall_s_per_job"]],
            "paper (of 20)": [count(v) for v in table["paper_of_20"]],
        }
    )


MARKS = {"robust behind": "▲", "robust ahead": "▼", "level": "="}
"""A method's mark in :func:`pivot`: ahead of the robust DMP (▲), behind it (▼), level with
it (=), by the exact McNemar test at :data:`ALPHA`."""


def pivot(table: pd.DataFrame) -> pd.DataFrame:
    """The table for a page's column: one row per Table I row, one column per method, each cell
    its held-out successes "k/n" with its mark against the robust DMP (:data:`MARKS`; a count
    of seeds other than the robust DMP's is added), and the paper's base and robust counts of
    20 last.  Costs per method are :func:`costs`' table."""
    order = [m for m in METHODS if m in set(table["method"])]
    order += [m for m in dict.fromkeys(table["method"]) if m not in order]
    rows = list(dict.fromkeys(zip(table["task"], table["chamfer_ratio"], strict=True)))
    cells: dict[str, list[str]] = {"row": [f"{t} {r:g}" for t, r in rows]}
    by = table.set_index(["task", "chamfer_ratio", "method"])
    for method in order:
        column = []
        for task, ratio in rows:
            if (task, ratio, method) not in by.index:
                column.append("–")
                continue
            r = by.loc[(task, ratio, method)]
            ref = (task, ratio, REFERENCE)
            seeds = by.loc[ref, "seeds"] if ref in by.index else r["seeds"]
            mark = MARKS.get(r["verdict"], "")
            n = int(r["seeds"])
            extra = "" if n == seeds else f" ({n} seed{'' if n == 1 else 's'})"
            column.append(f"{r['success']}/{r['trials']} {mark}".rstrip() + extra)
        cells[method] = column

    def paper(task, ratio, method) -> str:
        key = (task, ratio, method)
        value = by.loc[key, "paper_of_20"] if key in by.index else float("nan")
        return "–" if pd.isna(value) else f"{value:.0f}"

    cells["paper (base, robust)"] = [
        f"{paper(t, r, 'base')}, {paper(t, r, REFERENCE)}" for t, r in rows
    ]
    return pd.DataFrame(cells)


def verdict_lines(table: pd.DataFrame) -> str:
    """The verdicts in words, one Markdown bullet per Table I row: the robust DMP's count,
    then each method it is ahead of, level with or behind, with its count, gains:losses and
    p."""
    lines = []
    for (task, ratio), row in table.groupby(["task", "chamfer_ratio"], sort=False):
        ref = row[row["method"] == REFERENCE]
        if ref.empty:
            lines.append(f"- **{task} {ratio:g}**: no robust DMP job, nothing compared.")
            continue
        said = []
        for _, r in row[row["method"] != REFERENCE].iterrows():
            counts = f"{r['success']}/{r['trials']}, {r['gains']:.0f}:{r['losses']:.0f}"
            if r["verdict"] == "level":
                said.append(
                    f"level with {r['method']} ({counts}, p = {_p(r['p'])}: not significant)"
                )
            elif r["verdict"] in ("robust ahead", "robust behind"):
                word = "ahead of" if r["verdict"] == "robust ahead" else "behind"
                said.append(f"{word} {r['method']} ({counts}, p = {_p(r['p'])})")
        ref = ref.iloc[0]
        lines.append(
            f"- **{task} {ratio:g}**: the robust DMP inserts {ref['success']}/{ref['trials']}; "
            + ("; ".join(said) if said else "no other method on this row")
            + "."
        )
    return "\n".join(lines)


def costs(table: pd.DataFrame) -> pd.DataFrame:
    """Per method, over the Table I rows it has: the rows, the mean physics steps and wall
    time per job, and its physics steps over the robust DMP's on the rows both have."""
    rows = []
    ref = table[table["method"] == REFERENCE].set_index(["task", "chamfer_ratio"])
    for method, g in table.groupby("method", sort=False):
        keyed = g.set_index(["task", "chamfer_ratio"])
        common = keyed.index.intersection(ref.index)
        steps = keyed.loc[common, "physics_steps_per_job"].sum()
        rows.append(
            {
                "method": method,
                "rows": len(g),
                "physics_steps_per_job": g["physics_steps_per_job"].mean(),
                "over_robust": steps / ref.loc[common, "physics_steps_per_job"].sum()
                if len(common)
                else np.nan,
                "wall_s_per_job": g["wall_s_per_job"].mean(),
            }
        )
    return pd.DataFrame(rows)


def markdown(table: pd.DataFrame, notes: list[str]) -> str:
    """``baselines.md``: the table as Markdown, what its columns mean, and the notes."""
    lines = [
        "# Baselines beside the robust DMP",
        "",
        "Successes on each Table I row's held-out trials (every seed's 20), pooled over seeds; "
        f"gains:losses are the paired trials the robust DMP ({REFERENCE}, PI-BB) inserts and "
        "the method does not, and the reverse; the verdict is the exact McNemar test of "
        f"those (ahead or behind only at p < {ALPHA:g}). Physics steps per job: its rollouts "
        "(training and test) times the physics steps of one rollout.",
        "",
    ]
    if table.empty:
        lines.append("No finished job on a Table I row.")
    else:
        shown = view(table)
        lines.append("| " + " | ".join(shown.columns) + " |")
        lines.append("|" + "---|" * len(shown.columns))
        lines += ["| " + " | ".join(map(str, r)) + " |" for r in shown.itertuples(index=False)]
    if notes:
        lines += ["", "Notes:", "", *(f"- {n}" for n in notes)]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    prog = "mcexp baselines"
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n")[0])
    parser.add_argument("results", nargs="+", help="folders of finished job folders (sweeps)")
    parser.add_argument(
        "--out",
        default=None,
        help="write baselines.csv, baselines_jobs.csv, baselines.md, baselines.json (the notes) "
        "and feedback.csv, feedback_summary.csv (mcexp.analysis.feedback)",
    )
    args = parser.parse_args(argv)
    check_out(prog, args.out)
    refuse_missing(prog, args.results, "a folder of job folders")
    try:
        table, jobs, notes = baselines(args.results)
    except ValueError as err:  # PairingError among them
        refuse(prog, str(err))
    if jobs.empty:
        refuse(prog, f"no finished job on a Table I row under {', '.join(args.results)}")
    text = markdown(table, notes)
    print(text)
    if args.out:
        out = Path(args.out)
        write_csv(out / "baselines.csv", table)
        write_csv(out / "baselines_jobs.csv", jobs)
        (out / "baselines.md").write_text(text)
        doc = {"reference": REFERENCE, "alpha": ALPHA, "notes": notes}
        (out / "baselines.json").write_text(json.dumps(doc, indent=2, ensure_ascii=False) + "\n")
        sep = feedback.separation(jobs)
        write_csv(out / "feedback.csv", sep)
        write_csv(out / "feedback_summary.csv", feedback.summary(sep))


if __name__ == "__main__":
    main()

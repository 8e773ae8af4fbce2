"""``mcexp report SWEEP... [--maps D] [--transfer D] [--out D]``: tables.

Aggregates job folders (pandas) into Table I as CSV, Markdown and LaTeX: per (task, chamfer
ratio) and method the success counts of every training seed (median, min–max), the counts
pooled over seeds with a Wilson 95 % interval, and the paired exact McNemar test of robust
against base on the same test trials, beside the paper's numbers.  The headline table is the
paper's model (pose error on the target pose, ``frame="target"``); jobs trained and tested
with the error on the bore entrance get a second table.  Also the friction cross-test and the
stability study when their jobs are among the inputs, every learning curve, the friction-cone
regions, squeeze forces and trajectories, success scatters and success maps, and a
``report.md`` with the targets, the flat training curves and the wall times.

With ``--transfer DIR`` (written by ``mcexp transfer``) the report also
tests the policies' transfer: Table I in the proxy world (``trials_proxy.csv``: sim beside proxy per
method, base, robust and robust_dr, the paired McNemar tests in the proxy, the cost of domain
randomisation, the paper's real-world numbers), the friction cross-test in the proxy, and the
one-at-a-time gap sensitivity (``gaps.csv``: which range hurts which policy, ``gaps.png``).
None of it simulates.
"""

from __future__ import annotations

import argparse
import hashlib
import itertools
import json
import math
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from mcexp.analysis import plots
from mcexp.analysis.plots import mechanics, reality_gap, success, training
from mcexp.analysis.stats import ALPHA, as_bool, mcnemar, paired_discordant, wilson
from mcexp.core.paper import FRICTION_CLAIM, STABILITY_CLAIM, TABLE1, TABLE1_REAL, successes
from mcexp.core.paper import METHODS as PAPER_METHODS
from mcexp.experiment import checkpoint
from mcexp.experiment.jobfolder import check_out, find_jobs, read_nominal, read_trials, write_csv
from mcexp.experiment.train import FLAT, improvement
from mcexp.sim.params import TASKS

__all__ = [
    "PAPER_REAL",
    "PAPER_TABLE1",
    "collect",
    "friction_proxy_table",
    "friction_table",
    "gap_table",
    "mcnemar",
    "paired_discordant",
    "proxy_table",
    "proxy_views",
    "report",
    "stability_table",
    "table1",
    "table1_views",
    "wilson",
]

PAPER_TABLE1 = TABLE1
"""The paper's Table I, simulation rows (:data:`mcexp.core.paper.TABLE1`)."""
PAPER_REAL = TABLE1_REAL
"""The paper's Table I, real-world rows (:data:`mcexp.core.paper.TABLE1_REAL`); the other
rows have no real-world number."""

METHODS = PAPER_METHODS
PROXY_METHODS = ("base", "robust", "robust_dr")
"""The methods of Table I in the proxy world: robust_dr is robust trained with the proxy's
physics randomised over its scenarios."""
METHOD_NAMES = {"base": "Base DMP", "robust": "Robust DMP", "robust_dr": "Robust DMP + DR"}
DASH = "–"
LEGACY_FRAME = "entrance"
"""The frame of job folders written before ``metrics.json`` recorded one."""
TARGET_MEDIAN = 16
"""Target: the robust DMP's median over training seeds, successes of 20, on every row."""


def _improvement(path: Path) -> float:
    """:func:`mcexp.experiment.train.improvement` of a ``curve.csv`` (older ones lack
    ``best_total``: the best mean policy so far stands in)."""
    if not path.exists():
        return math.nan
    curve = pd.read_csv(path)
    if curve.empty:
        return 0.0
    if "best_total" not in curve:
        curve["best_total"] = curve["mean_total"].cummin()
    return improvement(curve.to_dict("records"))


def collect(paths) -> pd.DataFrame:
    """One row per finished job: its metrics (final cost flattened), folder and α.

    Job folders from before ``metrics.json`` recorded ``frame`` get ``"entrance"``; those
    without ``flat_curve`` get it from their ``curve.csv``.
    """
    rows = []
    for job in find_jobs(paths):
        m = json.loads((job / "metrics.json").read_text())
        cfg = OmegaConf.load(job / "config.yaml")
        row = {k: v for k, v in m.items() if not isinstance(v, dict)}
        row.update({f"final_{k}": v for k, v in m.get("final_cost", {}).items()})
        row["alpha4"] = float(cfg.cost.alpha[3])
        row["uncertainty"] = str(cfg.uncertainty.name)
        row["eval_mu"] = m.get("eval_mu", m.get("mu"))
        row["study"] = m.get("study", "table1")
        row["frame"] = m.get("frame", LEGACY_FRAME)
        if "flat_curve" not in m:
            row["improvement"] = _improvement(job / "curve.csv")
            row["flat_curve"] = bool(row["improvement"] < FLAT)
        row["sweep"], row["job"], row["path"] = job.parent.name, job.name, str(job)
        rows.append(row)
    return pd.DataFrame(rows)


def _defaults(df: pd.DataFrame) -> pd.DataFrame:
    """Columns that older or hand-made job tables may lack, filled as :func:`collect` does."""
    df = df.copy()
    for col, value in (
        ("frame", LEGACY_FRAME),
        ("seed", 0),
        ("study", "table1"),
        ("flat_curve", False),
    ):
        df[col] = df[col].fillna(value) if col in df else value
    df["flat_curve"] = df["flat_curve"].astype(bool)
    df["seed"] = df["seed"].astype(int)
    return df


def table1_jobs(df: pd.DataFrame, frame: str = "target") -> pd.DataFrame:
    """The Table I jobs (study ``table1``, tasks pih/mmpih) of one uncertainty frame."""
    if df.empty:
        return df
    df = _defaults(df)
    return df[
        (df["study"] == "table1") & df["task"].isin(["pih", "mmpih"]) & (df["frame"] == frame)
    ]


def _label(job: pd.Series) -> str:
    if "sweep" in job and "job" in job and isinstance(job["job"], str):
        return f"{job['sweep']}/{job['job']}"
    return f"{job['task']} {job['chamfer_ratio']:g} {job['method']} seed {job['seed']}"


def _one_per_seed(m: pd.DataFrame) -> pd.DataFrame:
    """One job per seed (the last finished where a seed appears twice), sorted by seed."""
    if m["seed"].duplicated().any():
        dup = sorted(set(m.loc[m["seed"].duplicated(), "seed"]))
        warnings.warn(
            f"several jobs for seed(s) {dup} of one Table I cell; keeping the last finished",
            stacklevel=3,
        )
        if "finished_at" in m:
            m = m.sort_values("finished_at")
        m = m.drop_duplicates("seed", keep="last")
    return m.sort_values("seed")


def table1(df: pd.DataFrame, frame: str = "target") -> pd.DataFrame:
    """Table I over training seeds from the ``frame`` jobs, in the paper's row order.

    Per row (task, chamfer ratio) and method ``M`` in base, robust: ``M_counts`` (successes
    per seed, in seed order), ``M_seeds`` (those seeds), ``M_n_seeds``, ``M_median``,
    ``M_min``, ``M_max``, pooled ``M_k``/``M_n`` (``M`` as the text "k/n"), ``M_rate``, its
    Wilson 95 % interval ``M_lo``/``M_hi``, ``M_flat`` (flat training curves) and
    ``M_flat_jobs`` (which), ``M_wall_s``.  The paired test over the seeds both methods have
    (``paired_seeds``, ``paired_trials``): ``b`` trials where robust succeeds and base fails,
    ``c`` the reverse, pooled over seeds, with the exact McNemar ``mcnemar_p`` (NaN where no
    seed has both methods or the jobs' ``trials.csv`` are not at hand).  The paper's counts:
    ``paper_base``/``paper_robust`` ("k/20") and ``paper_base_k``/``paper_robust_k``.
    """
    sel = table1_jobs(df, frame)
    out = []
    if sel.empty:
        return pd.DataFrame()
    for (task, ratio), g in sel.groupby(["task", "chamfer_ratio"], sort=False):
        row = {"task": task, "chamfer_ratio": float(ratio), "frame": frame}
        jobs = {}
        for method in METHODS:
            m = _one_per_seed(g[g["method"] == method])
            jobs[method] = m
            counts = [int(v) for v in m["success"]]
            k, n = int(m["success"].sum()), int(m["trials"].sum())
            lo, hi = wilson(k, n)
            flat = m[m["flat_curve"]]
            row.update(
                {
                    f"{method}_counts": counts,
                    f"{method}_seeds": [int(s) for s in m["seed"]],
                    f"{method}_n_seeds": len(m),
                    f"{method}_median": float(np.median(counts)) if counts else math.nan,
                    f"{method}_min": min(counts) if counts else math.nan,
                    f"{method}_max": max(counts) if counts else math.nan,
                    f"{method}_k": k,
                    f"{method}_n": n,
                    f"{method}": f"{k}/{n}" if n else "",
                    f"{method}_rate": k / n if n else math.nan,
                    f"{method}_lo": lo,
                    f"{method}_hi": hi,
                    f"{method}_flat": len(flat),
                    f"{method}_flat_jobs": [_label(j) for _, j in flat.iterrows()],
                    f"{method}_wall_s": float(m["wall_s"].sum()) if "wall_s" in m else math.nan,
                }
            )
        row.update(_paired(jobs["base"], jobs["robust"]))
        for method in METHODS:
            k = successes(task, ratio, method)
            row[f"paper_{method}"] = f"{k}/20" if k is not None else ""
            row[f"paper_{method}_k"] = k if k is not None else math.nan
        out.append(row)
    return _paper_order(pd.DataFrame(out))


def _paper_order(table: pd.DataFrame) -> pd.DataFrame:
    """Rows (task, chamfer ratio) in the paper's order, any other after them."""
    order = {key: i for i, key in enumerate(PAPER_TABLE1)}
    table = table.copy()
    table["_order"] = [
        order.get((t, round(float(r), 3)), len(order))
        for t, r in zip(table["task"], table["chamfer_ratio"], strict=True)
    ]
    return (
        table.sort_values(["_order", "task", "chamfer_ratio"], ascending=[True, True, False])
        .drop(columns="_order")
        .reset_index(drop=True)
    )


def _paired(base: pd.DataFrame, robust: pd.DataFrame) -> dict:
    """Discordant pairs of robust against base, pooled over the seeds both methods have."""
    seeds = sorted(set(base["seed"]) & set(robust["seed"]))
    row = {"paired_seeds": len(seeds), "paired_trials": 0, "b": 0, "c": 0, "mcnemar_p": 1.0}
    if not seeds or "path" not in base:  # nothing to pair, or no trials.csv at hand
        unknown = dict.fromkeys(("b", "c", "mcnemar_p"), math.nan)
        return {**row, **unknown, "paired_trials": 0 if not seeds else math.nan}
    for seed in seeds:
        trials = [read_trials(m.loc[m["seed"] == seed, "path"].iloc[0]) for m in (base, robust)]
        b, c, pairs = paired_discordant(*trials)
        row["b"] += b
        row["c"] += c
        row["paired_trials"] += pairs
    row["mcnemar_p"] = mcnemar(row["b"], row["c"])
    return row


def friction_table(df: pd.DataFrame) -> pd.DataFrame:
    """The 2 × 2 cross-test: policy trained for μ (rows) in a world of μ (columns)."""
    sel = df[df["study"] == "friction"]
    if sel.empty:
        return sel
    return (
        sel.assign(
            policy=[f"DMP_{m:g}" for m in sel["mu"]],
            world=[f"world mu={m:g}" for m in sel["eval_mu"]],
        )
        .pivot_table(index="policy", columns="world", values="success", aggfunc="sum")
        .astype(int)
        .reset_index()
    )


def stability_table(df: pd.DataFrame) -> pd.DataFrame:
    sel = df[df["study"] == "stability"]
    if sel.empty:
        return sel
    out = sel.assign(policy=["DMP_st" if a > 0 else "DMP_unst" for a in sel["alpha4"]])
    return (
        out[
            [
                "policy",
                "alpha4",
                "success",
                "trials",
                "crossed_fraction",
                "max_rotation_deg",
                "mean_squeeze_N",
            ]
        ]
        .sort_values("policy")
        .reset_index(drop=True)
    )


def _proxy_groups(trials_proxy: pd.DataFrame) -> dict[tuple[str, str], pd.DataFrame]:
    """The rows of ``trials_proxy.csv`` per job folder ``(sweep, job)``."""
    if trials_proxy is None or trials_proxy.empty:
        return {}
    return {
        (str(sweep), str(job)): g.reset_index(drop=True)
        for (sweep, job), g in trials_proxy.groupby(["sweep", "job"], sort=False)
    }


def _mean(m: pd.DataFrame, column: str) -> float:
    if column not in m or m.empty or m[column].isna().all():
        return math.nan
    return float(m[column].mean())


def _proxy_pairs(first: dict, second: dict, names: tuple[str, str], prefix: str = "") -> dict:
    """Discordant proxy trials of ``second`` against ``first`` (per seed their proxy trials,
    paired on ``(seed, trial)``), pooled over the seeds both have: ``b`` where the second
    succeeds and the first fails, ``c`` the reverse, and the exact McNemar ``p``."""
    seeds = sorted(set(first) & set(second))
    row = {"paired_seeds": len(seeds), "paired_trials": 0, "b": 0, "c": 0}
    if not seeds:
        row.update(b=math.nan, c=math.nan)
    for seed in seeds:
        b, c, pairs = paired_discordant(first[seed], second[seed], names=names)
        row["b"] += b
        row["c"] += c
        row["paired_trials"] += pairs
    row["p"] = mcnemar(row["b"], row["c"]) if seeds else math.nan
    return {f"{prefix}{k}": v for k, v in row.items()}


def proxy_table(df: pd.DataFrame, trials_proxy: pd.DataFrame) -> pd.DataFrame:
    """Table I in the proxy world, in the paper's row order, from the target-frame Table I
    jobs of ``df`` (:func:`collect`) and the rows of ``trials_proxy.csv`` (matched on the
    job folder: ``sweep`` and ``job``).

    Per row (task, chamfer ratio) and method ``M`` in base, robust, robust_dr: in sim
    ``M_n_seeds``, ``M_sim_counts``, pooled ``M_sim_k``/``M_sim_n``; in the proxy
    ``M_proxy_seeds``, ``M_proxy_counts`` (successes per seed, seed order), pooled
    ``M_proxy_k``/``M_proxy_n``, ``M_proxy_rate`` and its Wilson 95 % interval
    ``M_proxy_lo``/``M_proxy_hi``; the mean training time ``M_wall_s_mean`` and rollouts
    ``M_rollouts_mean`` of its jobs.  A method without jobs (or without proxy trials) has
    NaN counts.  The exact McNemar tests in the proxy, pairs matched on (seed, trial) and
    pooled over the seeds both have: robust against base (``paired_seeds``,
    ``paired_trials``, ``b`` where robust succeeds and base fails, ``c`` the reverse, ``p``)
    and robust_dr against robust (the same with ``dr_``: ``dr_b`` where robust_dr succeeds
    and robust fails).  The paper's real-world numbers (:data:`PAPER_REAL`):
    ``paper_real_base``/``paper_real_robust`` ("k/20", "–" where it has none) and
    ``paper_real_base_k``/``paper_real_robust_k``.
    """
    sel = table1_jobs(df, "target")
    if sel.empty:
        return pd.DataFrame()
    groups = _proxy_groups(trials_proxy)
    out, missing = [], []
    for (task, ratio), g in sel.groupby(["task", "chamfer_ratio"], sort=False):
        row = {"task": task, "chamfer_ratio": float(ratio), "frame": "target"}
        proxy = {}
        for method in PROXY_METHODS:
            m = _one_per_seed(g[g["method"] == method])
            trials = {}
            for _, job in m.iterrows():
                found = groups.get((str(job.get("sweep")), str(job.get("job"))))
                if found is None:
                    missing.append(_label(job))
                else:
                    trials[int(job["seed"])] = found
            proxy[method] = trials
            counts = [int(as_bool(t["success"]).sum()) for t in trials.values()]
            k = sum(counts) if trials else math.nan
            n = sum(len(t) for t in trials.values()) if trials else math.nan
            lo, hi = wilson(k, n) if trials else (math.nan, math.nan)
            row.update(
                {
                    f"{method}_n_seeds": len(m),
                    f"{method}_sim_counts": [int(v) for v in m["success"]],
                    f"{method}_sim_k": int(m["success"].sum()) if len(m) else math.nan,
                    f"{method}_sim_n": int(m["trials"].sum()) if len(m) else math.nan,
                    f"{method}_proxy_seeds": sorted(trials),
                    f"{method}_proxy_counts": counts,
                    f"{method}_proxy_k": k,
                    f"{method}_proxy_n": n,
                    f"{method}_proxy_rate": k / n if trials and n else math.nan,
                    f"{method}_proxy_lo": lo,
                    f"{method}_proxy_hi": hi,
                    f"{method}_wall_s_mean": _mean(m, "wall_s"),
                    f"{method}_rollouts_mean": _mean(m, "rollouts_simulated"),
                }
            )
        row.update(_proxy_pairs(proxy["base"], proxy["robust"], ("base", "robust")))
        row.update(
            _proxy_pairs(proxy["robust"], proxy["robust_dr"], ("robust", "robust_dr"), "dr_")
        )
        for method in METHODS:
            k = successes(task, ratio, method, PAPER_REAL)
            row[f"paper_real_{method}"] = f"{k}/20" if k is not None else DASH
            row[f"paper_real_{method}_k"] = k if k is not None else math.nan
        out.append(row)
    if missing:
        warnings.warn(
            f"no proxy trials for {len(missing)} job(s), e.g. {missing[0]}: run "
            "mcexp transfer on their sweeps",
            stacklevel=2,
        )
    return _paper_order(pd.DataFrame(out))


def friction_proxy_table(df: pd.DataFrame, trials_proxy: pd.DataFrame) -> pd.DataFrame:
    """The friction cross-test in sim and in the proxy: one row per policy ``DMP_μ`` (trained
    for μ) and world (tested at μ), with ``sim_k``/``sim_n`` (successes, trials, summed over
    its jobs) and ``proxy_k``/``proxy_n`` (the same jobs' proxy trials; NaN without any)."""
    if df.empty:
        return pd.DataFrame()
    sel = _defaults(df)
    sel = sel[sel["study"] == "friction"]
    if sel.empty:
        return pd.DataFrame()
    groups = _proxy_groups(trials_proxy)
    rows = []
    for (mu, eval_mu), g in sel.groupby(["mu", "eval_mu"]):
        found = [groups.get((str(j["sweep"]), str(j["job"]))) for _, j in g.iterrows()]
        found = [t for t in found if t is not None]
        rows.append(
            {
                "policy": f"DMP_{mu:g}",
                "world": f"world mu={eval_mu:g}",
                "mu": float(mu),
                "eval_mu": float(eval_mu),
                "jobs": len(g),
                "sim_k": int(g["success"].sum()),
                "sim_n": int(g["trials"].sum()),
                "proxy_k": sum(int(as_bool(t["success"]).sum()) for t in found)
                if found
                else math.nan,
                "proxy_n": sum(len(t) for t in found) if found else math.nan,
            }
        )
    return pd.DataFrame(rows)


def friction_proxy_view(table: pd.DataFrame) -> pd.DataFrame:
    """The 2 × 2 of :func:`friction_proxy_table`: policy rows, world columns, each cell the
    successes "sim / proxy" ("–" where not measured)."""
    cells = table.assign(
        cell=[
            f"{_count(sk)} / {_count(pk)}"
            for sk, pk in zip(table["sim_k"], table["proxy_k"], strict=True)
        ]
    )
    view = cells.pivot(index="policy", columns="world", values="cell").fillna(DASH)
    view.columns = [f"{w} (sim / proxy)" for w in view.columns]
    return view.reset_index()


def _policy_rows(pooled: pd.DataFrame) -> pd.DataFrame:
    """One row per policy of pooled gaps, in the paper's row order, then by method."""
    policies = pooled[["task", "chamfer_ratio", "method"]].drop_duplicates()
    rows = {key: i for i, key in enumerate(PAPER_TABLE1)}
    methods = {m: i for i, m in enumerate(PROXY_METHODS)}
    policies = policies.assign(
        _row=[
            rows.get((t, round(float(r), 3)), len(rows))
            for t, r in zip(policies["task"], policies["chamfer_ratio"], strict=True)
        ],
        _method=[methods.get(m, len(methods)) for m in policies["method"]],
    )
    return (
        policies.sort_values(
            ["_row", "task", "chamfer_ratio", "_method", "method"],
            ascending=[True, True, False, True, True],
        )
        .drop(columns=["_row", "_method"])
        .reset_index(drop=True)
    )


def gap_table(gaps: pd.DataFrame) -> pd.DataFrame:
    """The one-at-a-time gap sensitivity pooled over training seeds (rows of ``gaps.csv``):
    one row per policy (``policy`` "task ratio method", in the paper's order) with
    ``seeds``, ``trials`` (summed), ``sim`` (its successes in sim, "k/n"), then one column per
    range and level (labelled with its value, e.g. "k_c −20 %") holding the change in
    successes against the same trials in sim (success − sim_success, summed over seeds)."""
    if gaps is None or gaps.empty:
        return pd.DataFrame()
    pooled = reality_gap.pool_gaps(gaps)
    labels = list(dict.fromkeys(pooled["label"]))
    rows = []
    for _, pol in _policy_rows(pooled).iterrows():
        g = pooled[
            (pooled["task"] == pol["task"])
            & (pooled["chamfer_ratio"] == pol["chamfer_ratio"])
            & (pooled["method"] == pol["method"])
        ].set_index("label")
        sim, n = int(g["sim_success"].iloc[0]), int(g["trials"].iloc[0])
        row = {
            "policy": f"{pol['task']} {pol['chamfer_ratio']:g} {pol['method']}",
            "task": pol["task"],
            "chamfer_ratio": float(pol["chamfer_ratio"]),
            "method": pol["method"],
            "seeds": int(g["seeds"].max()),
            "trials": n,
            "sim": f"{sim}/{n}",
        }
        row.update({label: g["change"].get(label, math.nan) for label in labels})
        rows.append(row)
    return pd.DataFrame(rows)


def _change(v) -> str:
    """A change in successes, signed ("+2", "−3", "0"; "–" where not measured)."""
    if pd.isna(v):
        return DASH
    return "0" if v == 0 else f"{int(v):+d}".replace("-", "−")


def _gap_worst(gaps: pd.DataFrame, top: int = 2) -> list[str]:
    """Per policy the ``top`` ranges that cost it the most successes against sim (and any
    tied with the last of them)."""
    table = gap_table(gaps)
    labels = [c for c in table.columns if c not in GAP_KEYS]
    lines = []
    for _, row in table.iterrows():
        changes = pd.Series({label: row[label] for label in labels}).dropna()
        worst = changes[changes < 0].sort_values(kind="stable")
        if len(worst) > top:  # the ranges tied with the last one listed stay in
            worst = worst[worst <= worst.iloc[top - 1]]
        what = (
            "; ".join(f"{label}: {_change(c)}" for label, c in worst.items())
            if len(worst)
            else "no single range lowers its successes"
        )
        seeds = f"{row['seeds']} seed" + "s" * (row["seeds"] != 1)
        lines.append(f"- {row['policy']} (sim {row['sim']}, {seeds}): {what}")
    return lines


GAP_KEYS = ("policy", "task", "chamfer_ratio", "method", "seeds", "trials", "sim")
"""The columns of :func:`gap_table` before its ranges."""


def _markdown(df: pd.DataFrame, floats: str = "{:.3g}") -> str:
    def cell(v):
        return floats.format(v) if isinstance(v, float) else str(v)

    lines = ["| " + " | ".join(map(str, df.columns)) + " |", "|" + "---|" * len(df.columns)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join(lines) + "\n"


def _spread(table: pd.DataFrame, method: str, dash: str = "–") -> list[str]:
    return [
        f"{med:g} [{lo:g}{dash}{hi:g}]" if n else ""
        for med, lo, hi, n in zip(
            table[f"{method}_median"],
            table[f"{method}_min"],
            table[f"{method}_max"],
            table[f"{method}_n_seeds"],
            strict=True,
        )
    ]


def _pooled(table: pd.DataFrame, method: str) -> list[str]:
    return [
        f"{k}/{n} [{lo:.2f}, {hi:.2f}]" if n else ""
        for k, n, lo, hi in zip(
            table[f"{method}_k"],
            table[f"{method}_n"],
            table[f"{method}_lo"],
            table[f"{method}_hi"],
            strict=True,
        )
    ]


def _discordant(table: pd.DataFrame) -> list[str]:
    return [
        "" if pd.isna(b) else f"{int(b)}:{int(c)}"
        for b, c in zip(table["b"], table["c"], strict=True)
    ]


def _p(table: pd.DataFrame) -> list[str]:
    return ["" if pd.isna(p) else f"{p:.2g}" for p in table["mcnemar_p"]]


def _seeds(table: pd.DataFrame) -> list[str]:
    return [
        f"{nb}" if nb == nr else f"base {nb}, robust {nr}"
        for nb, nr in zip(table["base_n_seeds"], table["robust_n_seeds"], strict=True)
    ]


def table1_views(table: pd.DataFrame) -> tuple[pd.DataFrame, str]:
    """The printable Table I (CSV/Markdown) and its LaTeX: per method the successes of 20 per
    training seed as "median [min–max]" and pooled over seeds as "k/n [Wilson 95 % CI]", the
    discordant pairs robust:base and McNemar's p, and the paper's numbers."""
    view = pd.DataFrame(
        {
            "Task": table["task"],
            "Chamfer-to-peg ratio": table["chamfer_ratio"],
            "Base DMP (ours), per seed: median [min–max]": _spread(table, "base"),
            "Base DMP (ours), pooled k/n [95% CI]": _pooled(table, "base"),
            "Robust DMP (ours), per seed: median [min–max]": _spread(table, "robust"),
            "Robust DMP (ours), pooled k/n [95% CI]": _pooled(table, "robust"),
            "Robust − base discordant b:c": _discordant(table),
            "McNemar p": _p(table),
            "Base DMP (paper)": table["paper_base"],
            "Robust DMP (paper)": table["paper_robust"],
            "Seeds": _seeds(table),
        }
    )
    tex = [
        "\\begin{tabular}{llccccccccc}",
        "\\toprule",
        " & & \\multicolumn{2}{c}{Base (ours)} & \\multicolumn{2}{c}{Robust (ours)} & & & "
        "\\multicolumn{2}{c}{Paper} & \\\\",
        "Task & Ratio & per seed & pooled & per seed & pooled & $b{:}c$ & McNemar $p$ & "
        "Base & Robust & Seeds \\\\",
        "\\midrule",
    ]
    columns = zip(
        table["task"],
        table["chamfer_ratio"],
        _spread(table, "base", "--"),
        _pooled(table, "base"),
        _spread(table, "robust", "--"),
        _pooled(table, "robust"),
        _discordant(table),
        _p(table),
        table["paper_base"],
        table["paper_robust"],
        _seeds(table),
        strict=True,
    )
    for task, ratio, *cells in columns:
        tex.append(f"{task} & {ratio:.3f} & " + " & ".join(map(str, cells)) + " \\\\")
    tex += ["\\bottomrule", "\\end{tabular}"]
    return view, "\n".join(tex).replace("%", "\\%") + "\n"


def _count(k) -> str:
    return DASH if pd.isna(k) else f"{int(k)}"


def _kn(k, n) -> str:
    return DASH if pd.isna(k) or pd.isna(n) or not n else f"{int(k)}/{int(n)}"


def _proxy_cells(table: pd.DataFrame, method: str) -> tuple[list[str], list[str], list[str]]:
    """Per row of :func:`proxy_table` and ``method``: sim "k/n", proxy per seed (seed
    order) and proxy pooled "k/n [Wilson 95 % CI]"."""
    sim = [
        _kn(k, n) for k, n in zip(table[f"{method}_sim_k"], table[f"{method}_sim_n"], strict=True)
    ]
    per_seed = [", ".join(map(str, c)) or DASH for c in table[f"{method}_proxy_counts"]]
    pooled = [
        DASH if pd.isna(k) or not n else f"{int(k)}/{int(n)} [{lo:.2f}, {hi:.2f}]"
        for k, n, lo, hi in zip(
            table[f"{method}_proxy_k"],
            table[f"{method}_proxy_n"],
            table[f"{method}_proxy_lo"],
            table[f"{method}_proxy_hi"],
            strict=True,
        )
    ]
    return sim, per_seed, pooled


def _bc(table: pd.DataFrame, prefix: str = "") -> list[str]:
    return [
        DASH if pd.isna(b) else f"{int(b)}:{int(c)}"
        for b, c in zip(table[f"{prefix}b"], table[f"{prefix}c"], strict=True)
    ]


def _pp(table: pd.DataFrame, prefix: str = "") -> list[str]:
    return [DASH if pd.isna(p) else f"{p:.2g}" for p in table[f"{prefix}p"]]


def _cost(table: pd.DataFrame, method: str) -> list[str]:
    return [
        DASH if pd.isna(w) else f"{w:.0f} s / {DASH if pd.isna(r) else f'{r:.0f}'}"
        for w, r in zip(
            table[f"{method}_wall_s_mean"], table[f"{method}_rollouts_mean"], strict=True
        )
    ]


def proxy_views(table: pd.DataFrame) -> tuple[pd.DataFrame, str]:
    """The printable Table I in the proxy world (CSV/Markdown) and its LaTeX: per method the
    successes in sim pooled over seeds, in the proxy per seed and pooled with a Wilson 95 %
    interval; the proxy's discordant pairs and McNemar p of robust against base and of
    robust_dr against robust; the mean training wall time and rollouts of robust and
    robust_dr; the paper's real-world numbers."""
    cols: dict[str, list] = {
        "Task": list(table["task"]),
        "Chamfer-to-peg ratio": list(table["chamfer_ratio"]),
    }
    for method in PROXY_METHODS:
        sim, per_seed, pooled = _proxy_cells(table, method)
        name = METHOD_NAMES[method]
        cols[f"{name}, sim pooled k/n"] = sim
        cols[f"{name}, proxy per seed"] = per_seed
        cols[f"{name}, proxy pooled k/n [95% CI]"] = pooled
    cols.update(
        {
            "Proxy: robust − base b:c": _bc(table),
            "Proxy: McNemar p": _pp(table),
            "Proxy: robust_dr − robust b:c": _bc(table, "dr_"),
            "Proxy: McNemar p (DR)": _pp(table, "dr_"),
            "Robust training: wall / rollouts (mean)": _cost(table, "robust"),
            "Robust + DR training: wall / rollouts (mean)": _cost(table, "robust_dr"),
            "Base DMP (paper, real)": list(table["paper_real_base"]),
            "Robust DMP (paper, real)": list(table["paper_real_robust"]),
        }
    )
    view = pd.DataFrame(cols)
    heads = " & ".join(
        f"\\multicolumn{{3}}{{c}}{{{METHOD_NAMES[m]} (ours)}}" for m in PROXY_METHODS
    )
    tex = [
        "\\begin{tabular}{ll" + "c" * (len(cols) - 2) + "}",
        "\\toprule",
        f" & & {heads} & \\multicolumn{{2}}{{c}}{{Robust vs base}} & "
        "\\multicolumn{2}{c}{DR vs robust} & \\multicolumn{2}{c}{Training (mean)} & "
        "\\multicolumn{2}{c}{Paper, real} \\\\",
        "Task & Ratio & "
        + " & ".join(["sim & proxy per seed & proxy pooled"] * len(PROXY_METHODS))
        + " & $b{:}c$ & $p$ & $b{:}c$ & $p$ & robust & robust DR & Base & Robust \\\\",
        "\\midrule",
    ]
    for values in zip(*cols.values(), strict=True):
        task, ratio, *cells = values
        cells = [str(c).replace("–", "--") for c in cells]
        tex.append(f"{task} & {ratio:.3f} & " + " & ".join(cells) + " \\\\")
    tex += ["\\bottomrule", "\\end{tabular}"]
    return view, "\n".join(tex).replace("%", "\\%") + "\n"


def _verdict(oks: list) -> str:
    """met (every row measured and holding), NOT met (a measured row fails), or not
    measured (no row fails, some or all unmeasured)."""
    if any(ok is False for ok in oks):
        return "NOT met"
    if oks and all(ok is True for ok in oks):
        return "met"
    return "not measured"


def _measured(row: pd.Series, method: str) -> bool:
    n = row[f"{method}_proxy_n"]
    return pd.notna(n) and n > 0


def _proxy_beats(pt: pd.DataFrame) -> tuple[list, list[str]]:
    """Per row whether robust beats base in the proxy (pooled, McNemar p < ALPHA), None where
    not measured, and the row's numbers in words."""
    oks, parts = [], []
    for label, (_, row) in zip(_rows(pt), pt.iterrows(), strict=True):
        if not (_measured(row, "base") and _measured(row, "robust")) or not row["paired_seeds"]:
            oks.append(None)
            parts.append(f"{label} not measured")
            continue
        rk, bk = row["robust_proxy_k"], row["base_proxy_k"]
        oks.append(bool(rk > bk and row["p"] < ALPHA))
        parts.append(
            f"{label} robust {_kn(rk, row['robust_proxy_n'])} vs base "
            f"{_kn(bk, row['base_proxy_n'])}, b:c {int(row['b'])}:{int(row['c'])}, "
            f"p = {row['p']:.2g}"
        )
    return oks, parts


def _proxy_targets(pt: pd.DataFrame) -> list[str]:
    """The targets in the proxy world, each met, NOT met or not measured, with numbers."""
    oks, parts = _proxy_beats(pt)
    real = [
        (t, round(float(r), 3)) in PAPER_REAL
        for t, r in zip(pt["task"], pt["chamfer_ratio"], strict=True)
    ]
    real_oks = [ok for ok, is_real in zip(oks, real, strict=True) if is_real]
    real_parts = [p for p, is_real in zip(parts, real, strict=True) if is_real]
    lines = ["### Targets in the proxy world", ""]
    lines.append(
        f"- {_verdict(oks)}: (a) robust > base in the proxy on every row, exact McNemar "
        f"p < {ALPHA:g} on the proxy trials paired on (seed, trial), pooled over seeds ("
        + "; ".join(parts)
        + ")"
    )
    lines.append(
        f"- {_verdict(real_oks)}: (a) the same on the rows the paper tested on hardware ("
        + ("; ".join(real_parts) or "none among the inputs")
        + ")"
    )
    dr_oks, dr_parts = [], []
    for label, (_, row) in zip(_rows(pt), pt.iterrows(), strict=True):
        if not (_measured(row, "robust") and _measured(row, "robust_dr")):
            dr_oks.append(None)
            dr_parts.append(f"{label} not measured")
            continue
        rate_dr = row["robust_dr_proxy_k"] / row["robust_dr_proxy_n"]
        rate_r = row["robust_proxy_k"] / row["robust_proxy_n"]
        dr_oks.append(bool(rate_dr >= rate_r))
        test = (
            f"b:c {int(row['dr_b'])}:{int(row['dr_c'])}, p = {row['dr_p']:.2g}"
            if row["dr_paired_seeds"]
            else "no seed in common"
        )
        dr_parts.append(
            f"{label} robust_dr {_kn(row['robust_dr_proxy_k'], row['robust_dr_proxy_n'])} vs "
            f"robust {_kn(row['robust_proxy_k'], row['robust_proxy_n'])}, {test}"
        )
    lines.append(
        f"- {_verdict(dr_oks)}: (b) robust_dr >= robust in the proxy on every row (pooled "
        "success rate; b:c robust_dr succeeds where robust fails : the reverse, exact McNemar p "
        "on the paired proxy trials) (" + "; ".join(dr_parts) + ")"
    )
    lines.append(
        "- reported, not a target: successes from sim to proxy pooled over every row: "
        + "; ".join(_sim_to_proxy(pt, m) for m in PROXY_METHODS)
    )
    lines.append("- reported, not a target: " + _dr_cost(pt))
    return [*lines, ""]


def _sim_to_proxy(pt: pd.DataFrame, method: str) -> str:
    have = pt[pt[f"{method}_proxy_n"].fillna(0) > 0]
    if have.empty:
        return f"{method} not measured"
    sim = _kn(have[f"{method}_sim_k"].sum(), have[f"{method}_sim_n"].sum())
    proxy = _kn(have[f"{method}_proxy_k"].sum(), have[f"{method}_proxy_n"].sum())
    return f"{method} {sim} → {proxy}"


def _dr_cost(pt: pd.DataFrame) -> str:
    """What domain randomisation costs in training: mean wall time and rollouts per job, on
    the rows that have both robust and robust_dr jobs."""
    both = (pt["robust_n_seeds"] > 0) & (pt["robust_dr_n_seeds"] > 0)
    weights = {m: pt[f"{m}_n_seeds"].where(both, 0) for m in ("robust", "robust_dr")}
    means = {}
    for m, w in weights.items():
        for what in ("wall_s", "rollouts"):
            v = pt[f"{m}_{what}_mean"]
            ok = v.notna() & (w > 0)
            means[m, what] = float((v[ok] * w[ok]).sum() / w[ok].sum()) if ok.any() else math.nan
    if math.isnan(means["robust_dr", "wall_s"]):
        return "the cost of domain randomisation is not measured (no robust_dr jobs)"
    ratio = means["robust_dr", "wall_s"] / means["robust", "wall_s"]
    rollouts = means["robust_dr", "rollouts"] / means["robust", "rollouts"]
    return (
        f"training a robust_dr policy took {means['robust_dr', 'wall_s']:.0f} s and "
        f"{means['robust_dr', 'rollouts']:.0f} rollouts on average against robust's "
        f"{means['robust', 'wall_s']:.0f} s and {means['robust', 'rollouts']:.0f} "
        f"(× {ratio:.2g} the time, × {rollouts:.2g} the rollouts; rows with both: "
        + ", ".join(label for label, ok in zip(_rows(pt), both, strict=True) if ok)
        + ")"
    )


def _times(df: pd.DataFrame) -> list[str]:
    """Elapsed time of each sweep (first job start to last job end) and its summed job time."""
    lines = ["| sweep | jobs | elapsed (min) | summed job time (min) |", "|---|---|---|---|"]
    for sweep, g in df.groupby("sweep"):
        elapsed = math.nan
        if "finished_at" in g and g["finished_at"].notna().all():
            elapsed = (g["finished_at"].max() - (g["finished_at"] - g["wall_s"]).min()) / 60
        lines.append(f"| {sweep} | {len(g)} | {elapsed:.1f} | {g['wall_s'].sum() / 60:.1f} |")
    return lines


def _stage_times(paths, maps: Path | None) -> list[str]:
    """Rows of the times table for the stages that are not sweeps: each probe grid
    (``probe.csv`` at or below ``paths``: its cells' summed wall time) and the success maps
    (``timing.json`` written by :mod:`mcexp.studies.maps`)."""
    lines = []
    grids = {p for path in map(Path, paths) for p in [path, *path.glob("**/")]}
    for folder in sorted(g for g in grids if (g / "probe.csv").exists()):
        probe = pd.read_csv(folder / "probe.csv")
        minutes = probe["wall_s"].sum() / 60
        lines.append(f"| {folder.name} probe grid | {len(probe)} cells | {minutes:.1f} | – |")
    if maps is not None and (maps / "timing.json").exists():
        timing = json.loads((maps / "timing.json").read_text())
        lines.append(f"| maps | {timing['jobs']} | {timing['wall_s'] / 60:.1f} | – |")
    return lines


def _rows(t1: pd.DataFrame) -> list[str]:
    return [f"{t} {r:g}" for t, r in zip(t1["task"], t1["chamfer_ratio"], strict=True)]


def _declines(t1: pd.DataFrame) -> tuple[bool, list[str]]:
    """Whether base's pooled rate falls (never rises, not all equal) as the chamfer shrinks,
    within each task; and the rates per task."""
    ok, parts = True, []
    for task, g in t1.groupby("task", sort=False):
        rates = list(g.sort_values("chamfer_ratio", ascending=False)["base_rate"])
        falls = len(rates) > 1 and all(a >= b for a, b in itertools.pairwise(rates))
        falls = falls and len(set(rates)) > 1
        ok &= falls
        parts.append(
            f"{task} {'yes' if falls else 'no'} ("
            + " → ".join(
                f"{r:g}: {rate:.2f}"
                for r, rate in zip(sorted(g["chamfer_ratio"], reverse=True), rates, strict=True)
            )
            + ")"
        )
    return ok, parts


def _targets(t1: pd.DataFrame) -> list[str]:
    """The reproduction targets on Table I, each marked met or NOT met with its numbers."""
    rows = _rows(t1)
    have = (t1["robust_n_seeds"] > 0) & (t1["base_n_seeds"] > 0)
    median_ok = bool(len(t1)) and bool((t1["robust_median"] >= TARGET_MEDIAN).all())
    beats = (t1["robust_k"] > t1["base_k"]) & (t1["mcnemar_p"] < ALPHA) & have
    flat = {m: list(itertools.chain.from_iterable(t1[f"{m}_flat_jobs"])) for m in METHODS}
    declines, parts = _declines(t1)
    lines = ["## Targets", ""]
    lines.append(
        f"- {'met' if median_ok else 'NOT met'}: robust median over seeds >= "
        f"{TARGET_MEDIAN}/20 on every row ("
        + "; ".join(f"{row} {m:g}" for row, m in zip(rows, t1["robust_median"], strict=True))
        + ")"
    )
    lines.append(
        f"- {'met' if bool(len(t1)) and bool(beats.all()) else 'NOT met'}: robust > base on "
        f"every row with McNemar p < {ALPHA:g} ("
        + "; ".join(
            f"{row} robust {r} vs base {b}, b:c {d}, p = {p}"
            for row, r, b, d, p in zip(
                rows,
                t1["robust"],
                t1["base"],
                [d or "n/a" for d in _discordant(t1)],
                [p or "n/a" for p in _p(t1)],
                strict=True,
            )
        )
        + ")"
    )
    lines.append(
        f"- {'met' if not flat['robust'] else 'NOT met'}: no robust training ended with a "
        f"flat curve (improved by < {FLAT:.0%}); flat Table I jobs: "
        + "; ".join(
            f"{m} {len(jobs)}" + (": " + ", ".join(f"`{j}`" for j in jobs) if jobs else "")
            for m, jobs in flat.items()
        )
    )
    lines.append(
        "- reported, not a target: base's pooled rate declines as the chamfer shrinks within "
        f"each task: {'yes' if declines else 'no'}; " + "; ".join(parts)
    )
    return [*lines, ""]


def _flat_jobs(df: pd.DataFrame) -> list[str]:
    """Every job whose training curve is flat (improved by less than FLAT)."""
    df = _defaults(df)
    flat = df[df["flat_curve"]]
    lines = [
        "## Flat training curves",
        "",
        f"Jobs whose best policy improved on the first mean policy by less than {FLAT:.0%}: "
        f"{len(flat)} of {len(df)}.",
        "",
    ]
    for _, job in flat.iterrows():
        gain = job.get("improvement", math.nan)
        lines.append(
            f"- `{_label(job)}` ({job['study']}, {job.get('task', '')}, "
            f"{job.get('method', '')}, seed {job['seed']}, frame {job['frame']}, "
            f"improvement {gain:.1%})"
        )
    return [*lines, ""]


def _write(path: Path, text: str) -> None:
    checkpoint.atomic_write_bytes(path, text.encode())


def _first_seed(g: pd.DataFrame) -> dict[str, pd.Series]:
    """Per method the job of the smallest training seed (the smallest both methods share,
    where they share one): the one policy the scatters and maps show."""
    seeds = {m: set(g.loc[g["method"] == m, "seed"]) for m in METHODS}
    common = seeds["base"] & seeds["robust"]
    out = {}
    for m in METHODS:
        if seeds[m]:
            seed = min(common or seeds[m])
            out[m] = g[(g["method"] == m) & (g["seed"] == seed)].iloc[-1]
    return out


def _job_title(row: pd.Series) -> str:
    """A job as a figure names it: its task, chamfer ratio, method, seed and study, then
    the sweep folder and job name it was read from."""
    what = f"{row['task']} {row['chamfer_ratio']:g} {row['method']}, seed {row['seed']}"
    if row["study"] == "friction":
        what += f" (friction study: trained at μ = {row['mu']:g}, tested at {row['eval_mu']:g})"
    elif row["study"] == "stability":
        what += f" (stability study: α4 = {row['alpha4']:g})"
    elif row["study"] != "table1":
        what += f" ({row['study']} study)"
    return f"{what}\n{row['sweep']}/{row['job']}"


def _stem(name: str, limit: int = 200) -> str:
    """``name`` as a file stem short enough for any file system (a long Hydra job name keeps
    its start and gets a digest of the whole)."""
    if len(name.encode()) <= limit:
        return name
    digest = hashlib.sha1(name.encode()).hexdigest()[:12]
    return name.encode()[: limit - 13].decode(errors="ignore") + "-" + digest


def _figures(df: pd.DataFrame, out: Path, maps: Path | None) -> list[str]:
    figs = out / "figures"
    made = []
    df = _defaults(df)
    for _, row in df.iterrows():
        curve = pd.read_csv(Path(row["path"]) / "curve.csv")
        stem = figs / "curves" / _stem(f"{row['sweep']}__{row['job']}")
        made += plots.save(
            training.learning_curve(curve, _job_title(row), flat=bool(row["flat_curve"])),
            stem,
        )
    pih = TASKS["pih"]
    made += plots.save(
        mechanics.friction_region(
            [0.6, 0.05], r=pih.r, half_width=pih.grasp / 2, half_height=pih.grasp_height / 2
        ),
        figs / "friction_region",
    )
    own = df[(df["study"] == "friction") & (df["eval_mu"] == df["mu"])]
    if not own.empty:
        made += _policy_figures(
            own, lambda r: f"DMP_{r['mu']:g}", figs / "friction", {"squeeze": FRICTION_CLAIM}
        )
    thin = df[df["study"] == "stability"]
    if not thin.empty:
        made += _policy_figures(
            thin,
            lambda r: "DMP_st" if r["alpha4"] > 0 else "DMP_unst",
            figs / "stability",
            {"trajectories": STABILITY_CLAIM},
        )
    for (task, ratio), g in table1_jobs(df, "target").groupby(["task", "chamfer_ratio"]):
        jobs = _first_seed(g)
        trials = {f"{m}, seed {job['seed']}": read_trials(job["path"]) for m, job in jobs.items()}
        counts = {
            f"{m}, seed {job['seed']}": successes(task, ratio, m)
            for m, job in jobs.items()
            if successes(task, ratio, m) is not None
        }
        made += plots.save(
            success.success_scatter(trials, f"{task}, chamfer ratio {ratio:g}", counts),
            figs / f"trials_{task}_{ratio:g}",
        )
        if maps is not None:
            grids = {}
            for m, job in jobs.items():
                csv = maps / f"{job['sweep']}__{job['job']}.csv"
                if csv.exists():
                    grids[f"{m}, seed {job['seed']}"] = pd.read_csv(csv)
            if grids:
                made += plots.save(
                    success.success_map(grids, f"{task}, chamfer ratio {ratio:g}"),
                    figs / f"map_{task}_{ratio:g}",
                )
    return [str(p) for p in made]


PATH_KEYS = {"u": "controls", "z": "z", "pivots": "pivots"}
"""What :func:`mcexp.analysis.plots.mechanics.trajectories` draws, from a job's nominal rollout."""


def _policy_figures(jobs: pd.DataFrame, label, stem: Path, claims: dict[str, str]) -> list[Path]:
    """Squeeze force and trajectories of each job's policy at the estimated pose, read from
    its ``nominal.npz``; ``claims``: the paper's finding under the title of the ``squeeze``
    or ``trajectories`` figure."""
    forces, paths = {}, {}
    for _, row in jobs.iterrows():
        nominal = read_nominal(row["path"])
        if nominal is None:
            raise ValueError(
                f"{row['path']}: no nominal.npz (written by every job since it was added)"
            )
        forces[label(row)] = (nominal["time"], nominal["normal_force"])
        paths[label(row)] = {k: nominal[v] for k, v in PATH_KEYS.items()}
    return plots.save(
        mechanics.squeeze_forces(forces, paper=claims.get("squeeze", "")),
        stem.with_name(stem.name + "_squeeze"),
    ) + plots.save(
        mechanics.trajectories(paths, paper=claims.get("trajectories", "")),
        stem.with_name(stem.name + "_trajectories"),
    )


HEADLINE = "Table I (simulation, pose error on the target pose z_tgt, the paper's model)"
ENTRANCE = "Table I, pose error on the bore entrance (frame entrance)"
ENTRANCE_NOTE = (
    "Under the entrance frame a rotation error tilts the bore about its own mouth and moves "
    "it sideways by nothing; under the target frame the 505 mm lever between the object's "
    "frame and the entrance (the calibrated 500 mm peg) turns σθ = 3.63° into about 32 mm "
    "of lateral error."
)
SEEDS_NOTE = (
    "Each cell: every training seed's policy on its own 20 held-out test trials; per seed "
    "the median [min–max] successes of 20, pooled over seeds k/n with a Wilson 95 % "
    "interval; b:c are the test trials where robust succeeds and base fails (b) and the "
    "reverse (c), base and robust of one seed being tested on the same trials, pooled over "
    "seeds; p is the two-sided exact McNemar test of b against c."
)


def _table1_outputs(t1: pd.DataFrame, out: Path, name: str, title: str) -> list[str]:
    view, tex = table1_views(t1)
    write_csv(out / f"{name}.csv", t1)
    _write(out / f"{name}.md", _markdown(view))
    _write(out / f"{name}.tex", tex)
    return [f"## {title}", "", SEEDS_NOTE, "", _markdown(view)]


PROXY = "Table I in the proxy world"
PROXY_NOTE = (
    "The proxy world (`mcexp.core.world`, `conf/world/proxy.yaml`) stands in for the paper's "
    "hardware, which this reproduction does not have: every finished policy is tested again "
    "on its own 20 held-out trials (the same hole poses as in sim, moved by one camera bias "
    "per run), each trial with its own physics drawn from the proxy's ranges{ranges}. It is "
    "a model of a reality gap, not the paper's robot: the paper's real-world counts stand "
    "beside it for orientation only. Base, robust and robust_dr policies of one training "
    "seed face the same proxy trials, so they are paired on (seed, trial) as in sim; b:c "
    "count the proxy trials where the second method succeeds and the first fails (b) and "
    "the reverse (c), pooled over seeds, with the two-sided exact McNemar p. robust_dr is "
    "robust trained with the proxy's physics randomised over its scenarios; its training "
    "time and rollouts are its cost."
)
FRICTION_PROXY_NOTE = (
    "The same policies and worlds in the proxy (each trial's physics drawn from the proxy's "
    "ranges, the pads' friction as a factor on the world's μ): successes \"sim / proxy\" "
    "of {n} trials per cell."
)
GAPS = "Gap sensitivity: one proxy range at a time"
GAPS_NOTE = (
    "Each policy tested on its own test trials with one range of the proxy alone at an "
    "extreme (everything else the model): the change in successes against the same trials "
    "in sim, summed over training seeds (of the trials in the column `trials`). "
    "`gaps.png` draws it; `gaps.csv`/`gaps.md` hold it."
)


def _ranges_text(world: dict) -> str:
    """The proxy's ranges in words, from ``transfer.json``'s ``world``."""
    if not world:
        return ""
    names = {
        "pad_mu": "pad friction",
        "hole_mu": "hole friction",
        "kc": "each arm's impedance stiffness k_c",
        "damping": "its damping",
        "mass": "the object's mass",
    }
    parts = [f"{name} ±{100 * world[k]:g} %" for k, name in names.items() if world.get(k)]
    if world.get("grasp_offset"):
        parts.append(f"the grasp ±{1e3 * world['grasp_offset']:g} mm along the peg")
    if world.get("latency"):
        parts.append(f"set points 0–{1e3 * world['latency']:g} ms late")
    if world.get("setpoint_noise"):
        parts.append(f"set-point noise of σ = {1e3 * world['setpoint_noise']:g} mm")
    bias = []
    if world.get("camera_bias_xy"):
        bias.append(f"±{1e3 * world['camera_bias_xy']:g} mm")
    if world.get("camera_bias_theta_deg"):
        bias.append(f"±{world['camera_bias_theta_deg']:g}°")
    text = " (" + ", ".join(parts) + ")" if parts else ""
    if bias:
        text += f", and a camera bias within {' and '.join(bias)}"
    return text


def read_transfer(folder: str | Path) -> tuple[pd.DataFrame, pd.DataFrame | None, dict]:
    """``trials_proxy.csv``, ``gaps.csv`` (None without it) and ``transfer.json`` ({}
    without it) of a folder written by ``mcexp transfer``."""
    folder = Path(folder)
    path = folder / "trials_proxy.csv"
    if not path.exists():
        raise ValueError(f"no trials_proxy.csv in {folder}: write it with mcexp transfer")
    trials = pd.read_csv(path)
    lacking = [c for c in ("sweep", "job", "trial", "success") if c not in trials]
    if lacking:
        raise ValueError(f"{path}: no column {lacking[0]} (not written by mcexp.studies.transfer?)")
    gaps = pd.read_csv(folder / "gaps.csv") if (folder / "gaps.csv").exists() else None
    if gaps is not None:
        lacking = [c for c in ("key", "level", "value", "success", "sim_success") if c not in gaps]
        if lacking:
            raise ValueError(f"{folder / 'gaps.csv'}: no column {lacking[0]}")
    summary_path = folder / "transfer.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    return trials, gaps, summary


def _proxy_outputs(df: pd.DataFrame, trials: pd.DataFrame, world: dict, out: Path):
    """The proxy Table I's files and its report.md section; the table."""
    pt = proxy_table(df, trials)
    lines = [f"## {PROXY}", "", PROXY_NOTE.format(ranges=_ranges_text(world)), ""]
    if pt.empty:
        return pt, [*lines, "No Table I jobs with frame target among the inputs.", ""]
    view, tex = proxy_views(pt)
    write_csv(out / "table1_proxy.csv", pt)
    _write(out / "table1_proxy.md", _markdown(view))
    _write(out / "table1_proxy.tex", tex)
    return pt, [*lines, _markdown(view), *_proxy_targets(pt)]


def _gap_outputs(df: pd.DataFrame, gaps: pd.DataFrame | None, out: Path):
    """The gap table, ``gaps.png`` and their report.md section; the figure's paths."""
    lines = [f"## {GAPS}", ""]
    if gaps is None:
        return [], [
            *lines,
            "No gaps.csv in the transfer folder (run mcexp.studies.transfer --gaps).",
            "",
        ]
    sel = table1_jobs(df, "target")
    jobs = (
        set(zip(sel["sweep"].astype(str), sel["job"].astype(str), strict=True))
        if not sel.empty
        else set()
    )
    mine = gaps[[(str(s), str(j)) in jobs for s, j in zip(gaps["sweep"], gaps["job"], strict=True)]]
    if mine.empty:
        return [], [*lines, "No Table I job with frame target among the gaps' jobs.", ""]
    table = gap_table(mine)
    write_csv(out / "gaps.csv", table)
    view = table.drop(columns=["task", "chamfer_ratio", "method"])
    for label in (c for c in view.columns if c not in GAP_KEYS):
        view[label] = [_change(v) for v in view[label]]
    _write(out / "gaps.md", _markdown(view))
    figures = plots.save(
        reality_gap.gap_bars(mine, rows=list(PAPER_TABLE1), real=PAPER_REAL), out / "gaps"
    )
    lines += [GAPS_NOTE, "", "The two ranges that hurt each policy most (ties listed too):", ""]
    return figures, [*lines, *_gap_worst(mine), ""]


def report(
    paths,
    out: str | Path = "results/report",
    maps: str | Path | None = None,
    transfer: str | Path | None = None,
    calibration: str | Path | None = None,
    uncalibrated=None,
) -> dict:
    """Write every table and figure for the job folders under ``paths`` into ``out``;
    ``transfer``: a folder written by ``mcexp transfer`` (the proxy world);
    ``calibration``: a folder written by ``mcexp calibration``;
    ``uncalibrated``: sweeps of the scene before the calibration (``physics=uncalibrated``),
    for the policies' strategy before and after."""
    out = Path(out)
    df = collect(paths)
    if df.empty:
        raise ValueError(f"no finished job folders under {', '.join(map(str, paths))}")
    proxy = None if transfer is None else read_transfer(transfer)
    write_csv(out / "jobs.csv", df)
    written = {"jobs": len(df)}
    maps = None if maps is None else Path(maps)
    times = [*_times(df), *_stage_times(paths, maps)]
    lines = ["# mcexp report", "", f"{len(df)} job folders.", "", *times, ""]
    figures = []
    t1 = table1(df, "target")
    if not t1.empty:
        lines += _table1_outputs(t1, out, "table1", HEADLINE)
        lines += _targets(t1)
        figures += plots.save(
            success.table1_seeds(t1, HEADLINE),
            out / "figures" / "table1_seeds",
        )
        written["table1_rows"] = len(t1)
    else:
        lines += [f"## {HEADLINE}", "", "No Table I jobs with frame target among the inputs.", ""]
    pt = None
    if proxy is not None:
        trials, gaps, summary = proxy
        pt, section = _proxy_outputs(df, trials, summary.get("world", {}), out)
        lines += section
        written["proxy_rows"] = len(pt)
        made, section = _gap_outputs(df, gaps, out)
        lines += section
        figures += made
        written["gap_figures"] = len(made)
    entrance = table1(df, "entrance")
    if not entrance.empty:
        lines += _table1_outputs(entrance, out, "table1_entrance", ENTRANCE)
        lines += [ENTRANCE_NOTE, ""]
        figures += plots.save(
            success.table1_seeds(entrance, ENTRANCE),
            out / "figures" / "table1_seeds_entrance",
        )
        written["table1_entrance_rows"] = len(entrance)
    lines += _calibration_outputs(df, t1, pt, calibration, uncalibrated, out, written)
    lines += _flat_jobs(df)
    for name, table in (("friction", friction_table(df)), ("stability", stability_table(df))):
        if not table.empty:
            write_csv(out / f"{name}.csv", table)
            _write(out / f"{name}.md", _markdown(table))
            lines += [f"## {name.capitalize()} study", "", _markdown(table)]
            written[name] = len(table)
            if name == "friction" and proxy is not None:
                lines += _friction_proxy_outputs(df, proxy[0], out)
    figures = [str(f) for f in figures] + _figures(df, out, None if maps is None else Path(maps))
    lines += ["## Figures", ""] + [
        f"- `{Path(f).relative_to(out)}`" for f in figures if f.endswith(".png")
    ]
    _write(out / "report.md", "\n".join(lines) + "\n")
    written["figures"] = len(figures)
    return written


def _calibration_outputs(df, t1, pt, calibration, uncalibrated, out: Path, written) -> list[str]:
    """The calibration and the predictions (:mod:`mcexp.analysis.predictions_section`): files
    under ``out/predictions`` and report.md lines."""
    from mcexp.analysis import predictions_section

    best = None
    if calibration is not None:
        path = Path(calibration) / "best.json"
        if not path.exists():
            raise ValueError(f"no best.json in {calibration}: run mcexp calibration")
        best = json.loads(path.read_text())
    before = collect(uncalibrated) if uncalibrated else None
    lines, tables = predictions_section.section(df, t1, pt, best, before)
    for name, table in tables.items():
        write_csv(out / "predictions" / f"{name}.csv", table)
    written["predictions"] = len(tables)
    return lines


def _friction_proxy_outputs(df: pd.DataFrame, trials: pd.DataFrame, out: Path) -> list[str]:
    """The friction cross-test in sim and in the proxy: files and report.md lines."""
    table = friction_proxy_table(df, trials)
    view = friction_proxy_view(table)
    write_csv(out / "friction_proxy.csv", table)
    _write(out / "friction_proxy.md", _markdown(view))
    n = set(table["sim_n"]) | set(table["proxy_n"].dropna())
    per = f"{int(n.pop())}" if len(n) == 1 else "the cell's"
    return [
        "### Friction cross-test in the proxy world",
        "",
        FRICTION_PROXY_NOTE.format(n=per),
        "",
        _markdown(view),
    ]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="mcexp report", description=__doc__.split("\n")[0])
    parser.add_argument("paths", nargs="+", help="sweep or job folders")
    parser.add_argument("--out", default="results/report")
    parser.add_argument("--maps", default=None, help="folder written by mcexp maps")
    parser.add_argument(
        "--transfer",
        default=None,
        metavar="DIR",
        help="folder written by mcexp transfer (trials_proxy.csv, gaps.csv)",
    )
    parser.add_argument(
        "--calibration",
        default=None,
        metavar="DIR",
        help="folder written by mcexp calibration (best.json)",
    )
    parser.add_argument(
        "--uncalibrated",
        nargs="+",
        default=None,
        metavar="SWEEP",
        help="sweeps of the scene before the calibration (physics=uncalibrated)",
    )
    args = parser.parse_args(argv)
    check_out("mcexp.analysis.report", args.out)
    try:
        written = report(
            args.paths, args.out, args.maps, args.transfer, args.calibration, args.uncalibrated
        )
    except ValueError as err:
        parser.exit(2, f"mcexp.analysis.report: error: {err}\n")
    print(", ".join(f"{k}: {v}" for k, v in written.items()) + f" -> {args.out}")


if __name__ == "__main__":
    main()

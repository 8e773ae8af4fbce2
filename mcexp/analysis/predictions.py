"""Every claim besides the calibrated base rows, judged as a prediction with a test each.

The calibration study (:mod:`mcexp.studies.calibration`) fits the scene's unstated quantities
to the paper's five simulated base counts and nothing else.  What the report then says of the
robust rows, of the paper's four observations, of the friction study and of the policies'
strategy is a prediction of that one calibration.  This module holds those judgements;
:mod:`mcexp.analysis.predictions_section` writes them as the report's section.

- :func:`straight_table`: the untrained straight insertion (Θ = 0) on each Table I row's own
  held-out trials (``trials.csv``'s ``straight_success``), beside the trained base DMP, with the
  paired exact McNemar test: how much of base's count its training decides.
- :func:`trend_test`: the Cochran–Armitage test for a trend in proportions (base falls as the
  chamfer shrinks).
- :func:`observations`: the paper's four observations (Section V-D) against Table I (and the
  proxy world's table where given), each with its measured numbers, its test and a verdict.
- :func:`friction_tests`: the friction study's mean squeeze per policy (paired Wilcoxon
  signed-rank test over the trials) and the 2 × 2 cross-test's exact paired tests.
- :func:`strategy_table`: what the robust policies do: their largest rotation and how tilted
  they meet the fixture (corner-first or square), beside base's.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy.stats import fisher_exact, norm

from mcexp.analysis.stats import ALPHA, as_bool, mcnemar, paired_discordant, signed_rank_greater
from mcexp.core.paper import TABLE1
from mcexp.experiment.jobfolder import read_trials

__all__ = [
    "CHI2_1DF_95",
    "CHI2_5DF_95",
    "CORNER_FIRST_DEG",
    "PAPER_TRIALS",
    "base_fit",
    "cost_table",
    "deviance",
    "fisher_p",
    "friction_tests",
    "observations",
    "stability_test",
    "straight_table",
    "strategy_table",
    "trend_test",
]

PAPER_TRIALS = 20
"""The paper's trials per Table I cell."""
CHI2_5DF_95 = 11.0705
"""χ² 95 % point, 5 degrees of freedom: the deviance of the five base rows that is still
consistent with the paper."""
CHI2_1DF_95 = 3.8415
"""χ² 95 % point, 1 degree of freedom: a profile within this of its minimum is not excluded."""


CORNER_FIRST_DEG = 10.0
"""A policy meets the fixture corner-first when its median tilt from the hole, as a corner
first reaches the fixture's top, exceeds this (a straight insertion meets it with the hole's
own error, 3.63° at one σ)."""


def trend_test(successes, trials, scores) -> tuple[float, float]:
    """Cochran–Armitage test for a linear trend of the success rate in ``scores``.

    ``successes``, ``trials`` and ``scores`` per group; returns ``(z, p)`` with ``p`` the
    one-sided p-value for a rate that *rises* with the score (``z > 0``).  ``z = T / √Var(T)``,
    ``T = Σ tᵢ (kᵢ − nᵢ p̄)``, ``Var(T) = p̄ (1 − p̄) [Σ nᵢ tᵢ² − (Σ nᵢ tᵢ)² / N]``;
    ``(nan, nan)`` where every trial has the same outcome.
    """
    k = np.asarray(successes, dtype=float)
    n = np.asarray(trials, dtype=float)
    t = np.asarray(scores, dtype=float)
    total = n.sum()
    p = k.sum() / total
    var = p * (1 - p) * (np.sum(n * t * t) - np.sum(n * t) ** 2 / total)
    if not var > 0:
        return math.nan, math.nan
    z = float(np.sum(t * (k - n * p)) / math.sqrt(var))
    return z, float(norm.sf(z))


def table1_jobs(df: pd.DataFrame) -> pd.DataFrame:
    """The Table I jobs (study ``table1``, tasks pih and mmpih) on the paper's target frame;
    a table without ``study`` or ``frame`` counts as Table I on the target frame."""
    if df.empty:
        return df
    study = df["study"] if "study" in df else pd.Series("table1", index=df.index)
    frame = df["frame"] if "frame" in df else pd.Series("target", index=df.index)
    return df[(study == "table1") & df["task"].isin(["pih", "mmpih"]) & (frame == "target")]


# ----------------------------------------------------------- agreement with the paper's counts


def deviance(successes, trials, paper=None, paper_trials: int = PAPER_TRIALS) -> float:
    """Binomial deviance of the paper's counts ``paper`` (default: Table I's five base counts)
    of ``paper_trials`` each under the rates ``successes / trials`` of the same rows.

    ``2 Σ [k log(k / n p) + (n − k) log((n − k) / n (1 − p))]`` over the rows, with ``p``
    held inside ``[1/(2 trials), 1 − 1/(2 trials)]``: a rate measured as 0 or 1 on ``trials``
    poses is not known to be exactly 0 or 1.
    """
    ks = np.asarray([k[0] for k in TABLE1.values()] if paper is None else paper, dtype=float)
    s = np.asarray(successes, dtype=float)
    t = np.broadcast_to(np.asarray(trials, dtype=float), s.shape)
    p = np.clip(s / t, 0.5 / t, 1 - 0.5 / t)
    n = float(paper_trials)
    total = 0.0
    for k, pk in zip(ks, p, strict=True):
        if k > 0:
            total += k * math.log(k / (n * pk))
        if n - k > 0:
            total += (n - k) * math.log((n - k) / (n * (1 - pk)))
    return 2.0 * total


def fisher_p(successes: int, trials: int, paper: int, paper_trials: int = PAPER_TRIALS) -> float:
    """Fisher's exact two-sided p of our ``successes / trials`` against the paper's count."""
    from scipy.stats import fisher_exact

    table = [[successes, trials - successes], [paper, paper_trials - paper]]
    return float(fisher_exact(table)[1])


# ------------------------------------------------------------------ the straight insertion


def _pooled_straight(jobs: pd.DataFrame) -> tuple[int, int, int, int, int] | None:
    """Over the jobs (base jobs of one row), pooled: straight successes, base successes,
    trials, b (base in, straight not) and c (straight in, base not); None where a job's
    trials have no ``straight_success`` (a job from before it).  A damaged trials table is
    refused (:func:`~mcexp.experiment.jobfolder.read_trials`), not taken for an older one."""
    ks = kb = n = b = c = 0
    for path in jobs["path"]:
        trials = read_trials(path)
        if "straight_success" not in trials:
            return None
        s, m = as_bool(trials["straight_success"]), as_bool(trials["success"])
        ks, kb, n = ks + int(s.sum()), kb + int(m.sum()), n + len(trials)
        b, c = b + int((m & ~s).sum()), c + int((s & ~m).sum())
    return ks, kb, n, b, c


def straight_table(df: pd.DataFrame) -> pd.DataFrame:
    """Per Table I row (target frame): the straight insertion's successes on the base jobs'
    held-out trials (the same trials robust faced), base's, the trials base's training won
    (``b``) and lost (``c``) against it, the exact McNemar p, and the paper's base count.
    Rows whose base jobs predate ``straight_success`` are left out."""
    sel = table1_jobs(df)
    out = []
    if sel.empty:
        return pd.DataFrame()
    for (task, ratio), g in sel[sel["method"] == "base"].groupby(
        ["task", "chamfer_ratio"], sort=False
    ):
        pooled = _pooled_straight(g)
        if pooled is None:
            continue
        ks, kb, n, b, c = pooled
        paper = TABLE1.get((task, round(float(ratio), 3)), (None, None))[0]
        out.append(
            {
                "task": task,
                "chamfer_ratio": float(ratio),
                "straight": ks,
                "base": kb,
                "trials": n,
                "b": b,
                "c": c,
                "p": mcnemar(b, c),
                "decided_by_training": (kb - ks) / n if n else math.nan,
                "paper_base": paper,
            }
        )
    return _in_paper_order(pd.DataFrame(out))


def _in_paper_order(table: pd.DataFrame) -> pd.DataFrame:
    """Rows in Table I's order (then any other), by ``task`` and ``chamfer_ratio``."""
    if table.empty:
        return table
    order = {key: i for i, key in enumerate(TABLE1)}
    rank = [
        order.get((t, round(float(r), 3)), len(order))
        for t, r in zip(table["task"], table["chamfer_ratio"], strict=True)
    ]
    return (
        table.assign(_rank=rank)
        .sort_values(["_rank", "task", "chamfer_ratio"])
        .drop(columns="_rank")
        .reset_index(drop=True)
    )


# --------------------------------------------------------------------------- observations


def _verdict(ok: bool | None) -> str:
    return "n/a" if ok is None else ("holds" if ok else "does NOT hold")


def _trend_observation(t1: pd.DataFrame) -> dict | None:
    """Observation 1, base falls as the chamfer shrinks: a trend test over the pih rows."""
    pih = t1[t1["task"] == "pih"].sort_values("chamfer_ratio")
    if len(pih) < 2:
        return None
    z, p = trend_test(pih["base_k"], pih["base_n"], pih["chamfer_ratio"])
    ok = bool(z > 0 and p < ALPHA) if not math.isnan(z) else False
    return {
        "claim": "base falls as the chamfer shrinks (pih)",
        "measured": ", ".join(
            f"{r:g}: {k}/{n}"
            for r, k, n in zip(
                pih["chamfer_ratio"][::-1],
                pih["base_k"][::-1],
                pih["base_n"][::-1],
                strict=True,
            )
        ),
        "test": f"Cochran–Armitage trend over the chamfer ratio, one-sided, z = {z:.2f}",
        "p": p,
        "verdict": _verdict(ok),
    }


def _mmpih_observation(t1: pd.DataFrame) -> dict | None:
    """Observation 2, mmpih at least as hard as pih at chamfer ratio 0.128 (base): Fisher."""
    rows = {(r.task, round(float(r.chamfer_ratio), 3)): r for r in t1.itertuples()}
    a, b = rows.get(("pih", 0.128)), rows.get(("mmpih", 0.128))
    if a is None or b is None:
        return None
    table = [[b.base_k, b.base_n - b.base_k], [a.base_k, a.base_n - a.base_k]]
    p = float(fisher_exact(table, alternative="greater")[1])
    return {
        "claim": "multiple peg-in-hole at least as hard as peg-in-hole at 0.128 (base)",
        "measured": f"mmpih {b.base_k}/{b.base_n}, pih {a.base_k}/{a.base_n}",
        "test": "Fisher's exact, one-sided: is mmpih's base rate higher than pih's?",
        "p": p,
        "verdict": _verdict(not p < ALPHA),
    }


def _proxy_observation(proxy: pd.DataFrame | None) -> dict | None:
    """Observation 3, base drops from sim to the proxy world while robust holds: Fisher on
    the counts pooled over rows and seeds."""
    if proxy is None or proxy.empty or "base_sim_k" not in proxy:
        return None
    kb, kbp = int(proxy["base_sim_k"].sum()), int(proxy["base_proxy_k"].sum())
    kr, krp = int(proxy["robust_sim_k"].sum()), int(proxy["robust_proxy_k"].sum())
    n = int(proxy["base_sim_n"].sum())
    p_base = float(fisher_exact([[kb, n - kb], [kbp, n - kbp]], alternative="greater")[1])
    p_robust = float(fisher_exact([[kr, n - kr], [krp, n - krp]], alternative="greater")[1])
    return {
        "claim": "base drops from sim to the real world (proxy) while robust holds",
        "measured": f"base {kb} → {kbp} of {n}, robust {kr} → {krp}",
        "test": "Fisher's exact, one-sided, sim against proxy pooled over rows and "
        f"seeds: base's drop p = {p_base:.2g}, robust's p = {p_robust:.2g}",
        "p": p_base,
        "verdict": _verdict(bool(p_base < ALPHA and not p_robust < ALPHA)),
    }


def _robust_observation(t1: pd.DataFrame) -> dict | None:
    """Observation 4, robust at least as good as base on every row: McNemar per row."""
    if not len(t1):
        return None
    ge = [
        (f"{r.task} {r.chamfer_ratio:g}", int(r.robust_k), int(r.base_k), float(r.mcnemar_p))
        for r in t1.itertuples()
    ]
    worse = [g for g in ge if g[1] < g[2] and g[3] < ALPHA]
    return {
        "claim": "robust at least as good as base on every row",
        "measured": "; ".join(f"{row} {r} vs {b}" for row, r, b, _ in ge),
        "test": "per row, exact McNemar on the paired trials (robust significantly "
        "worse counts against)",
        "p": min((g[3] for g in ge), default=math.nan),
        "verdict": _verdict(all(r >= b for _, r, b, _ in ge) and not worse),
    }


def observations(t1: pd.DataFrame, proxy: pd.DataFrame | None = None) -> list[dict]:
    """The paper's four observations (Section V-D) judged on Table I ``t1``
    (:func:`~mcexp.analysis.report.tables.table1`) and, for the third, the proxy world's table
    (:func:`~mcexp.analysis.report.tables.proxy_table`).  Each: ``claim``, ``measured``, ``test``,
    ``p``, ``verdict``; an observation its rows cannot judge is left out."""
    judged = (
        _trend_observation(t1),
        _mmpih_observation(t1),
        _proxy_observation(proxy),
        _robust_observation(t1),
    )
    return [o for o in judged if o is not None]


# -------------------------------------------------------------------------------- friction


_LOW, _HIGH = 0.05, 0.6
"""The friction study's two pad frictions (the paper's DMP_0.05 and DMP_0.6)."""


def _friction_cells(sel: pd.DataFrame) -> dict[tuple[float, float], dict[int, pd.DataFrame]]:
    """The friction jobs' trials: (trained μ, world μ) → seed → ``trials.csv``."""
    cells: dict[tuple[float, float], dict[int, pd.DataFrame]] = {}
    for r in sel.itertuples():
        key = (round(float(r.mu), 3), round(float(r.eval_mu), 3))
        seed = int(r.seed) if "seed" in sel else 0
        cells.setdefault(key, {})[seed] = read_trials(r.path)
    return cells


def _squeeze_test(low: dict, high: dict) -> dict | None:
    """DMP_0.05's mean squeeze against DMP_0.6's in one world, paired on (seed, trial) over
    the seeds both have: one-sided Wilcoxon signed-rank (does DMP_0.05 squeeze harder?)."""
    seeds = sorted(set(low) & set(high))
    if not seeds or any("mean_squeeze_N" not in t for s in seeds for t in (low[s], high[s])):
        return None
    pairs = pd.concat(
        [
            low[s][["trial", "mean_squeeze_N"]].merge(
                high[s][["trial", "mean_squeeze_N"]],
                on="trial",
                suffixes=("_low", "_high"),
                validate="1:1",
            )
            for s in seeds
        ],
        ignore_index=True,
    )
    diff = pairs["mean_squeeze_N_low"] - pairs["mean_squeeze_N_high"]
    p = signed_rank_greater(diff)
    return {
        "DMP_0.05": float(pairs["mean_squeeze_N_low"].mean()),
        "DMP_0.6": float(pairs["mean_squeeze_N_high"].mean()),
        "pairs": len(pairs),
        "p": p,
        "holds": bool(diff.mean() > 0 and p < ALPHA),
    }


def _cross_test(low: dict, high: dict) -> dict | None:
    """DMP_0.6 against DMP_0.05 in the low-friction world: the discordant pairs of each seed
    (``b``: DMP_0.05 succeeds where DMP_0.6 fails, ``c`` the reverse), pooled, and the exact
    McNemar test of the pooled counts."""
    seeds = sorted(set(low) & set(high))
    if not seeds:
        return None
    per_seed, pairs = {}, 0
    for s in seeds:
        b, c, n = paired_discordant(high[s], low[s], ("DMP_0.6", "DMP_0.05"))
        per_seed[s] = {
            "DMP_0.05": int(as_bool(low[s]["success"]).sum()),
            "DMP_0.6": int(as_bool(high[s]["success"]).sum()),
            "b": b,
            "c": c,
        }
        pairs += n
    total = {k: sum(v[k] for v in per_seed.values()) for k in ("DMP_0.05", "DMP_0.6", "b", "c")}
    p = mcnemar(total["b"], total["c"])
    return {
        **total,
        "seeds": len(seeds),
        "per_seed": per_seed,
        "trials": pairs,
        "p": p,
        "holds": bool(total["DMP_0.6"] < total["DMP_0.05"] and p < ALPHA),
    }


def friction_tests(df: pd.DataFrame) -> dict:
    """The friction study's tests on the paired trials, pooled over its training seeds (the
    jobs of one seed face the same holes, so trials pair on (seed, trial)): per world μ, each
    policy's successes and mean squeeze (N); DMP_0.05's squeeze against DMP_0.6's (paired
    Wilcoxon signed-rank over the pairs, one-sided: does DMP_0.05 squeeze harder?), and the
    cross-test DMP_0.6 against DMP_0.05 at μ = 0.05 (exact McNemar of the pooled discordant
    pairs; ``per_seed``: each seed's successes and ``b``, ``c``).  Empty without both
    policies."""
    sel = df[df["study"] == "friction"] if "study" in df else df.iloc[:0]
    if sel.empty:
        return {}
    cells = _friction_cells(sel)
    out: dict = {"cells": []}
    for (mu, world), by_seed in sorted(cells.items()):
        trials = pd.concat(by_seed.values(), ignore_index=True)
        out["cells"].append(
            {
                "policy": f"DMP_{mu:g}",
                "world_mu": world,
                "seeds": len(by_seed),
                "successes": int(as_bool(trials["success"]).sum()),
                "trials": len(trials),
                "mean_squeeze_N": float(trials["mean_squeeze_N"].mean())
                if "mean_squeeze_N" in trials
                else math.nan,
            }
        )
    for world in (_LOW, _HIGH):
        low, high = cells.get((_LOW, world)), cells.get((_HIGH, world))
        squeeze = _squeeze_test(low, high) if low and high else None
        if squeeze:
            out[f"squeeze_world_{world:g}"] = squeeze
    low, high = cells.get((_LOW, _LOW)), cells.get((_HIGH, _LOW))
    cross = _cross_test(low, high) if low and high else None
    if cross:
        out["cross_low"] = cross
    return out


# ------------------------------------------------------------------------------- stability


def stability_test(df: pd.DataFrame) -> dict:
    """The stability study (Section V-C) on its paired trials: DMP_st (with the stability
    cost, α4 > 0) against DMP_unst (α4 = 0): each one's successes and the fraction of time its
    controls crossed the contacts, the exact McNemar test of the pair, and whether the paper's
    claim holds (DMP_unst's controls cross more, and DMP_st succeeds at least as often)."""
    sel = df[df["study"] == "stability"] if "study" in df else df.iloc[:0]
    st, unst = sel[sel["alpha4"] > 0], sel[sel["alpha4"] == 0]
    if st.empty or unst.empty:
        return {}
    a, b = read_trials(st["path"].iloc[0]), read_trials(unst["path"].iloc[0])
    gained, lost, pairs = paired_discordant(b, a, ("DMP_unst", "DMP_st"))
    out = {
        "DMP_st": int(as_bool(a["success"]).sum()),
        "DMP_unst": int(as_bool(b["success"]).sum()),
        "trials": pairs,
        "b": gained,
        "c": lost,
        "p": mcnemar(gained, lost),
        "crossed_st": float(a["crossed_fraction"].mean()),
        "crossed_unst": float(b["crossed_fraction"].mean()),
    }
    out["holds"] = bool(out["crossed_unst"] > out["crossed_st"] and gained >= lost)
    return out


# -------------------------------------------------------------------------------- strategy


def strategy_table(df: pd.DataFrame) -> pd.DataFrame:
    """Per Table I row and method (target frame): the largest rotation of the object over the
    trials (°, median over seeds), the median tilt from the hole as a corner first reaches the
    fixture (°, over all trials), and ``corner_first`` (that tilt > :data:`CORNER_FIRST_DEG`)."""
    sel = table1_jobs(df)
    out = []
    if sel.empty or "max_rotation_deg" not in sel:
        return pd.DataFrame()
    for (task, ratio, method), g in sel.groupby(["task", "chamfer_ratio", "method"], sort=False):
        tilts = []
        for path in g["path"]:
            trials = read_trials(path)
            if "entry_tilt_deg" in trials:
                tilts += list(np.abs(trials["entry_tilt_deg"].dropna()))
        tilt = float(np.median(tilts)) if tilts else math.nan
        out.append(
            {
                "task": task,
                "chamfer_ratio": float(ratio),
                "method": method,
                "max_rotation_deg": float(np.median(g["max_rotation_deg"])),
                "entry_tilt_deg": tilt,
                "corner_first": bool(tilt > CORNER_FIRST_DEG) if tilts else pd.NA,
            }
        )
    return _in_paper_order(pd.DataFrame(out))


# ------------------------------------------------------------------------------ the cost


def cost_table(df: pd.DataFrame) -> pd.DataFrame:
    """Per Table I row (target frame): what the paper's cost J (Eq. J_i) says of insertion
    against not inserting.  The base jobs' held-out trials give the cost of a trial that
    succeeds and of one that fails (medians); ``paper_robust_J`` is what a policy with the
    paper's robust count would cost on average at those prices; ``robust_J`` and
    ``straight_J`` are the robust jobs' returned cost and their start's (the straight
    insertion) on their S training scenarios (medians over seeds)."""
    sel = table1_jobs(df)
    out = []
    if sel.empty:
        return pd.DataFrame()
    for (task, ratio), g in sel.groupby(["task", "chamfer_ratio"], sort=False):
        base, robust = g[g["method"] == "base"], g[g["method"] == "robust"]
        if base.empty:
            continue
        trials = pd.concat([read_trials(p) for p in base["path"]], ignore_index=True)
        if "cost" not in trials or not {"best_cost", "start_cost"} <= set(robust):
            continue
        ok = as_bool(trials["success"])
        c_ok = float(trials.loc[ok, "cost"].median()) if ok.any() else math.nan
        c_fail = float(trials.loc[~ok, "cost"].median()) if (~ok).any() else math.nan
        k = TABLE1.get((task, round(float(ratio), 3)), (None, None))[1]
        out.append(
            {
                "task": task,
                "chamfer_ratio": float(ratio),
                "success_J": c_ok,
                "failure_J": c_fail,
                "paper_robust_J": (k * c_ok + (20 - k) * c_fail) / 20
                if k is not None
                else math.nan,
                "robust_J": float(robust["best_cost"].median()) if len(robust) else math.nan,
                "straight_J": float(robust["start_cost"].median()) if len(robust) else math.nan,
            }
        )
    return _in_paper_order(pd.DataFrame(out))


# ------------------------------------------------------------------- the base rows, held out


def base_fit(t1: pd.DataFrame) -> dict:
    """Table I's base rows on their held-out trials against the paper's base counts: per row
    the pooled successes and Fisher's exact p, and the binomial deviance of the paper's five
    counts under the pooled rates (the calibration's targets, judged on trials it never saw)."""
    rows = []
    for r in t1.itertuples():
        paper = TABLE1.get((r.task, round(float(r.chamfer_ratio), 3)), (None, None))[0]
        if paper is None or not r.base_n:
            continue
        rows.append(
            {
                "row": f"{r.task} {r.chamfer_ratio:g}",
                "base": int(r.base_k),
                "trials": int(r.base_n),
                "paper": paper,
                "fisher_p": fisher_p(int(r.base_k), int(r.base_n), paper),
            }
        )
    complete = len(rows) == len(TABLE1)
    dev = deviance([r["base"] for r in rows], [r["trials"] for r in rows]) if complete else math.nan
    return {
        "rows": rows,
        "deviance": dev,
        "met": bool(complete and dev <= CHI2_5DF_95 and all(r["fisher_p"] >= 0.05 for r in rows)),
    }

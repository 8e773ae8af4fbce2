"""The verdicts of ``report.md`` in words: each reproduction target on Table I and in the proxy
world marked met, NOT met or not measured with the numbers behind it, and what is reported
beside them (flat training curves, the cost of domain randomisation, the ranges of the proxy
that hurt each policy most)."""

from __future__ import annotations

import itertools
import math

import pandas as pd

from mcexp.analysis.report.collect import job_label, with_defaults
from mcexp.analysis.report.tables import GAP_KEYS, PAPER_REAL, PROXY_METHODS, gap_table
from mcexp.analysis.report.views import change, discordant, kn, p_values
from mcexp.analysis.stats import ALPHA
from mcexp.core.paper import METHODS
from mcexp.experiment.train import FLAT

__all__ = [
    "TARGET_MEDIAN",
    "flat_jobs",
    "gap_worst",
    "proxy_targets",
    "row_labels",
    "table1_targets",
    "verdict",
]

TARGET_MEDIAN = 16
"""Target: the robust DMP's median over training seeds, successes of 20, on every row."""


def row_labels(t1: pd.DataFrame) -> list[str]:
    """Each row of a Table I as "task ratio"."""
    return [f"{t} {r:g}" for t, r in zip(t1["task"], t1["chamfer_ratio"], strict=True)]


def verdict(oks: list) -> str:
    """met (every row measured and holding), NOT met (a measured row fails), or not
    measured (no row fails, some or all unmeasured)."""
    if any(ok is False for ok in oks):
        return "NOT met"
    if oks and all(ok is True for ok in oks):
        return "met"
    return "not measured"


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


def _beats_line(t1: pd.DataFrame) -> str:
    """The target robust > base on every row with McNemar p < ALPHA, with each row's test."""
    have = (t1["robust_n_seeds"] > 0) & (t1["base_n_seeds"] > 0)
    beats = (t1["robust_k"] > t1["base_k"]) & (t1["mcnemar_p"] < ALPHA) & have
    return (
        f"- {'met' if bool(len(t1)) and bool(beats.all()) else 'NOT met'}: robust > base on "
        f"every row with McNemar p < {ALPHA:g} ("
        + "; ".join(
            f"{row} robust {r} vs base {b}, b:c {d}, p = {p}"
            for row, r, b, d, p in zip(
                row_labels(t1),
                t1["robust"],
                t1["base"],
                [d or "n/a" for d in discordant(t1)],
                [p or "n/a" for p in p_values(t1)],
                strict=True,
            )
        )
        + ")"
    )


def table1_targets(t1: pd.DataFrame) -> list[str]:
    """The reproduction targets on Table I, each marked met or NOT met with its numbers."""
    rows = row_labels(t1)
    median_ok = bool(len(t1)) and bool((t1["robust_median"] >= TARGET_MEDIAN).all())
    flat = {m: list(itertools.chain.from_iterable(t1[f"{m}_flat_jobs"])) for m in METHODS}
    declines, parts = _declines(t1)
    lines = ["## Targets", ""]
    lines.append(
        f"- {'met' if median_ok else 'NOT met'}: robust median over seeds >= "
        f"{TARGET_MEDIAN}/20 on every row ("
        + "; ".join(f"{row} {m:g}" for row, m in zip(rows, t1["robust_median"], strict=True))
        + ")"
    )
    lines.append(_beats_line(t1))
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


def flat_jobs(df: pd.DataFrame) -> list[str]:
    """Every job whose training curve is flat (improved by less than FLAT)."""
    df = with_defaults(df)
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
            f"- `{job_label(job)}` ({job['study']}, {job.get('task', '')}, "
            f"{job.get('method', '')}, seed {job['seed']}, frame {job['frame']}, "
            f"improvement {gain:.1%})"
        )
    return [*lines, ""]


def _measured(row: pd.Series, method: str) -> bool:
    n = row[f"{method}_proxy_n"]
    return pd.notna(n) and n > 0


def _proxy_beats(pt: pd.DataFrame) -> tuple[list, list[str]]:
    """Per row whether robust beats base in the proxy (pooled, McNemar p < ALPHA), None where
    not measured, and the row's numbers in words."""
    oks, parts = [], []
    for label, (_, row) in zip(row_labels(pt), pt.iterrows(), strict=True):
        if not (_measured(row, "base") and _measured(row, "robust")) or not row["paired_seeds"]:
            oks.append(None)
            parts.append(f"{label} not measured")
            continue
        rk, bk = row["robust_proxy_k"], row["base_proxy_k"]
        oks.append(bool(rk > bk and row["p"] < ALPHA))
        parts.append(
            f"{label} robust {kn(rk, row['robust_proxy_n'])} vs base "
            f"{kn(bk, row['base_proxy_n'])}, b:c {int(row['b'])}:{int(row['c'])}, "
            f"p = {row['p']:.2g}"
        )
    return oks, parts


def _dr_holds(pt: pd.DataFrame) -> tuple[list, list[str]]:
    """Per row whether robust_dr's pooled proxy rate is at least robust's, None where not
    measured, and the row's numbers in words."""
    oks, parts = [], []
    for label, (_, row) in zip(row_labels(pt), pt.iterrows(), strict=True):
        if not (_measured(row, "robust") and _measured(row, "robust_dr")):
            oks.append(None)
            parts.append(f"{label} not measured")
            continue
        rate_dr = row["robust_dr_proxy_k"] / row["robust_dr_proxy_n"]
        rate_r = row["robust_proxy_k"] / row["robust_proxy_n"]
        oks.append(bool(rate_dr >= rate_r))
        test = (
            f"b:c {int(row['dr_b'])}:{int(row['dr_c'])}, p = {row['dr_p']:.2g}"
            if row["dr_paired_seeds"]
            else "no seed in common"
        )
        parts.append(
            f"{label} robust_dr {kn(row['robust_dr_proxy_k'], row['robust_dr_proxy_n'])} vs "
            f"robust {kn(row['robust_proxy_k'], row['robust_proxy_n'])}, {test}"
        )
    return oks, parts


def proxy_targets(pt: pd.DataFrame) -> list[str]:
    """The targets in the proxy world, each met, NOT met or not measured, with numbers."""
    oks, parts = _proxy_beats(pt)
    real = [
        (t, round(float(r), 3)) in PAPER_REAL
        for t, r in zip(pt["task"], pt["chamfer_ratio"], strict=True)
    ]
    real_oks = [ok for ok, is_real in zip(oks, real, strict=True) if is_real]
    real_parts = [p for p, is_real in zip(parts, real, strict=True) if is_real]
    dr_oks, dr_parts = _dr_holds(pt)
    return [
        "### Targets in the proxy world",
        "",
        f"- {verdict(oks)}: (a) robust > base in the proxy on every row, exact McNemar "
        f"p < {ALPHA:g} on the proxy trials paired on (seed, trial), pooled over seeds ("
        + "; ".join(parts)
        + ")",
        f"- {verdict(real_oks)}: (a) the same on the rows the paper tested on hardware ("
        + ("; ".join(real_parts) or "none among the inputs")
        + ")",
        f"- {verdict(dr_oks)}: (b) robust_dr >= robust in the proxy on every row (pooled "
        "success rate; b:c robust_dr succeeds where robust fails : the reverse, exact McNemar p "
        "on the paired proxy trials) (" + "; ".join(dr_parts) + ")",
        "- reported, not a target: successes from sim to proxy pooled over every row: "
        + "; ".join(_sim_to_proxy(pt, m) for m in PROXY_METHODS),
        "- reported, not a target: " + _dr_cost(pt),
        "",
    ]


def _sim_to_proxy(pt: pd.DataFrame, method: str) -> str:
    have = pt[pt[f"{method}_proxy_n"].fillna(0) > 0]
    if have.empty:
        return f"{method} not measured"
    sim = kn(have[f"{method}_sim_k"].sum(), have[f"{method}_sim_n"].sum())
    proxy = kn(have[f"{method}_proxy_k"].sum(), have[f"{method}_proxy_n"].sum())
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
        + ", ".join(label for label, ok in zip(row_labels(pt), both, strict=True) if ok)
        + ")"
    )


def gap_worst(gaps: pd.DataFrame, top: int = 2) -> list[str]:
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
            "; ".join(f"{label}: {change(c)}" for label, c in worst.items())
            if len(worst)
            else "no single range lowers its successes"
        )
        seeds = f"{row['seeds']} seed" + "s" * (row["seeds"] != 1)
        lines.append(f"- {row['policy']} (sim {row['sim']}, {seeds}): {what}")
    return lines

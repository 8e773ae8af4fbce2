"""``python -m mcexp.report SWEEP_DIR... [--maps DIR] [--out DIR]``: tables and figures.

Aggregates job folders (pandas) into Table I as CSV, Markdown and LaTeX: per (task, chamfer
ratio) and method the success counts of every training seed (median, min–max), the counts
pooled over seeds with a Wilson 95 % interval, and the paired exact McNemar test of robust
against base on the same test trials, beside the paper's numbers.  The headline table is the
paper's model (pose error on the target pose, ``frame="target"``); jobs trained and tested
with the error on the bore entrance get a second table.  Also the friction cross-test and the
stability study when their jobs are among the inputs, every learning curve, the friction-cone
regions, squeeze forces and trajectories, success scatters and success maps, and a
``report.md`` with the targets, the flat training curves and the wall times.
"""

from __future__ import annotations

import argparse
import hashlib
import io
import itertools
import json
import math
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import OmegaConf
from scipy.stats import binomtest

from mcexp import checkpoint, plots
from mcexp.maps import find_jobs
from mcexp.replay import simulate_job
from mcexp.scene import TASKS
from mcexp.train import FLAT, improvement

__all__ = [
    "PAPER_TABLE1",
    "collect",
    "friction_table",
    "mcnemar",
    "paired_discordant",
    "report",
    "stability_table",
    "table1",
    "table1_views",
    "wilson",
]

PAPER_TABLE1 = {
    ("pih", 0.385): (12, 17),
    ("pih", 0.256): (9, 17),
    ("pih", 0.128): (6, 17),
    ("mmpih", 0.192): (8, 18),
    ("mmpih", 0.128): (5, 16),
}
"""The paper's Table I, simulation rows: (task, chamfer ratio) → (base, robust) of 20."""

METHODS = ("base", "robust")
LEGACY_FRAME = "entrance"
"""The frame of job folders written before ``metrics.json`` recorded one."""
TARGET_MEDIAN = 16
"""Target: the robust DMP's median over training seeds, successes of 20, on every row."""
ALPHA = 0.05
"""Target: robust beats base on every row at this McNemar level."""


def wilson(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a success rate ``k/n`` (scipy's ``binomtest``)."""
    if n <= 0:
        return math.nan, math.nan
    ci = binomtest(int(k), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)


def mcnemar(b: int, c: int) -> float:
    """Two-sided exact McNemar p-value of ``b`` against ``c`` discordant pairs (1 if none)."""
    if b + c == 0:
        return 1.0
    return float(binomtest(int(b), int(b + c), 0.5).pvalue)


def as_bool(values: pd.Series) -> pd.Series:
    if values.dtype == object:
        return values.astype(str).str.strip().str.lower().isin(["true", "1", "1.0"])
    return values.astype(bool)


def paired_discordant(base: pd.DataFrame, robust: pd.DataFrame) -> tuple[int, int, int]:
    """Pair two ``trials.csv`` tables on ``trial``: ``(b, c, pairs)`` with ``b`` trials where
    robust succeeds and base fails, ``c`` where base succeeds and robust fails."""
    pose = [c for c in ("dx_mm", "dy_mm", "dtheta_deg") if c in base and c in robust]
    pairs = base[["trial", "success", *pose]].merge(
        robust[["trial", "success", *pose]],
        on="trial",
        suffixes=("_base", "_robust"),
        validate="1:1",
    )
    for c in pose:
        if not np.allclose(pairs[f"{c}_base"], pairs[f"{c}_robust"], atol=1e-6):
            warnings.warn(
                f"paired trials differ in {c}: base and robust were not tested on the same "
                "hole poses",
                stacklevel=2,
            )
            break
    ok_b, ok_r = as_bool(pairs["success_base"]), as_bool(pairs["success_robust"])
    return int((ok_r & ~ok_b).sum()), int((ok_b & ~ok_r).sum()), len(pairs)


def _improvement(path: Path) -> float:
    """:func:`mcexp.train.improvement` of a ``curve.csv`` (older ones lack ``best_total``:
    the best mean policy so far stands in)."""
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


def _paper(task: str, ratio: float):
    return PAPER_TABLE1.get((task, round(float(ratio), 3)))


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
        paper = _paper(task, ratio)
        for i, method in enumerate(METHODS):
            row[f"paper_{method}"] = f"{paper[i]}/20" if paper else ""
            row[f"paper_{method}_k"] = paper[i] if paper else math.nan
        out.append(row)
    order = {key: i for i, key in enumerate(PAPER_TABLE1)}
    table = pd.DataFrame(out)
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
        trials = [
            pd.read_csv(Path(m.loc[m["seed"] == seed, "path"].iloc[0]) / "trials.csv")
            for m in (base, robust)
        ]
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
    (``timing.json`` written by :mod:`mcexp.maps`)."""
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


def _csv(df: pd.DataFrame) -> str:
    buf = io.StringIO()
    df.to_csv(buf, index=False)
    return buf.getvalue()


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
            plots.learning_curve(
                curve, f"{row['sweep']}/{row['job']}", flat=bool(row["flat_curve"])
            ),
            stem,
        )
    pih = TASKS["pih"]
    made += plots.save(
        plots.friction_region(
            [0.6, 0.05], r=pih.r, half_width=pih.grasp / 2, half_height=pih.grasp_height / 2
        ),
        figs / "friction_region",
    )
    own = df[(df["study"] == "friction") & (df["eval_mu"] == df["mu"])]
    if not own.empty:
        made += _policy_figures(own, lambda r: f"DMP_{r['mu']:g}", figs / "friction")
    thin = df[df["study"] == "stability"]
    if not thin.empty:
        made += _policy_figures(
            thin, lambda r: "DMP_st" if r["alpha4"] > 0 else "DMP_unst", figs / "stability"
        )
    for (task, ratio), g in table1_jobs(df, "target").groupby(["task", "chamfer_ratio"]):
        jobs = _first_seed(g)
        trials = {
            f"{m}, seed {job['seed']}": pd.read_csv(Path(job["path"]) / "trials.csv")
            for m, job in jobs.items()
        }
        made += plots.save(plots.success_scatter(trials), figs / f"trials_{task}_{ratio:g}")
        if maps is not None:
            grids = {}
            for m, job in jobs.items():
                csv = maps / f"{job['sweep']}__{job['job']}.csv"
                if csv.exists():
                    grids[f"{m}, seed {job['seed']}"] = pd.read_csv(csv)
            if grids:
                made += plots.save(
                    plots.success_map(grids, f"{task}, chamfer ratio {ratio:g}"),
                    figs / f"map_{task}_{ratio:g}",
                )
    return [str(p) for p in made]


def _policy_figures(jobs: pd.DataFrame, label, stem: Path) -> list[Path]:
    """Squeeze force and trajectories of each job's policy at the estimated pose."""
    forces, paths = {}, {}
    for _, row in jobs.iterrows():
        _, traj, _ = simulate_job(row["path"], np.zeros(3))
        forces[label(row)] = (traj.time, traj.normal_force[0])
        paths[label(row)] = {"u": traj.controls[0], "z": traj.z[0], "pivots": traj.pivots[0]}
    return plots.save(
        plots.squeeze_forces(forces), stem.with_name(stem.name + "_squeeze")
    ) + plots.save(plots.trajectories(paths), stem.with_name(stem.name + "_trajectories"))


HEADLINE = "Table I (simulation, pose error on the target pose z_tgt, the paper's model)"
ENTRANCE = "Table I, pose error on the bore entrance (frame entrance)"
ENTRANCE_NOTE = (
    "Under the entrance frame a rotation error tilts the bore about its own mouth and moves "
    "it sideways by nothing; under the target frame the 55 mm lever between the object's "
    "frame and the entrance turns σθ = 3.63° into about 3.5 mm of lateral error."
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
    _write(out / f"{name}.csv", _csv(t1))
    _write(out / f"{name}.md", _markdown(view))
    _write(out / f"{name}.tex", tex)
    return [f"## {title}", "", SEEDS_NOTE, "", _markdown(view)]


def report(paths, out: str | Path = "results/report", maps: str | Path | None = None) -> dict:
    """Write every table and figure for the job folders under ``paths`` into ``out``."""
    out = Path(out)
    df = collect(paths)
    if df.empty:
        raise ValueError(f"no finished job folders under {', '.join(map(str, paths))}")
    _write(out / "jobs.csv", _csv(df))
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
            plots.table1_seeds(t1, HEADLINE),
            out / "figures" / "table1_seeds",
        )
        written["table1_rows"] = len(t1)
    else:
        lines += [f"## {HEADLINE}", "", "No Table I jobs with frame target among the inputs.", ""]
    entrance = table1(df, "entrance")
    if not entrance.empty:
        lines += _table1_outputs(entrance, out, "table1_entrance", ENTRANCE)
        lines += [ENTRANCE_NOTE, ""]
        figures += plots.save(
            plots.table1_seeds(entrance, ENTRANCE),
            out / "figures" / "table1_seeds_entrance",
        )
        written["table1_entrance_rows"] = len(entrance)
    lines += _flat_jobs(df)
    for name, table in (("friction", friction_table(df)), ("stability", stability_table(df))):
        if not table.empty:
            _write(out / f"{name}.csv", _csv(table))
            _write(out / f"{name}.md", _markdown(table))
            lines += [f"## {name.capitalize()} study", "", _markdown(table)]
            written[name] = len(table)
    figures = [str(f) for f in figures] + _figures(df, out, None if maps is None else Path(maps))
    lines += ["## Figures", ""] + [
        f"- `{Path(f).relative_to(out)}`" for f in figures if f.endswith(".png")
    ]
    _write(out / "report.md", "\n".join(lines) + "\n")
    written["figures"] = len(figures)
    return written


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m mcexp.report", description=__doc__.split("\n")[0]
    )
    parser.add_argument("paths", nargs="+", help="sweep or job folders")
    parser.add_argument("--out", default="results/report")
    parser.add_argument("--maps", default=None, help="folder written by python -m mcexp.maps")
    args = parser.parse_args(argv)
    try:
        written = report(args.paths, args.out, args.maps)
    except ValueError as err:
        parser.exit(2, f"mcexp.report: error: {err}\n")
    print(", ".join(f"{k}: {v}" for k, v in written.items()) + f" -> {args.out}")


if __name__ == "__main__":
    main()

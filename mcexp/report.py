"""``python -m mcexp.report SWEEP_DIR... [--maps DIR] [--out DIR]``: tables and figures.

Aggregates job folders (pandas) into Table I (ours beside the paper's, with Wilson 95 %
intervals) as CSV, Markdown and LaTeX, the friction cross-test and the stability study when
their jobs are among the inputs, every learning curve, the friction-cone regions, squeeze
forces and trajectories, success scatters and success maps, and a ``report.md`` with the wall
times.
"""

from __future__ import annotations

import argparse
import io
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from mcexp import checkpoint, plots
from mcexp.maps import find_jobs
from mcexp.replay import simulate_job
from mcexp.scene import TASKS

__all__ = [
    "PAPER_TABLE1",
    "collect",
    "friction_table",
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


def wilson(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval of a success rate ``k/n`` (95 % by default)."""
    if n <= 0:
        return math.nan, math.nan
    p = k / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def collect(paths) -> pd.DataFrame:
    """One row per finished job: its metrics (final cost flattened), folder and α."""
    rows = []
    for job in find_jobs(paths):
        m = json.loads((job / "metrics.json").read_text())
        cfg = OmegaConf.load(job / "config.yaml")
        row = {k: v for k, v in m.items() if not isinstance(v, dict)}
        row.update({f"final_{k}": v for k, v in m["final_cost"].items()})
        row["alpha4"] = float(cfg.cost.alpha[3])
        row["uncertainty"] = str(cfg.uncertainty.name)
        row["eval_mu"] = m.get("eval_mu", m["mu"])
        row["study"] = m.get("study", "table1")
        row["sweep"], row["job"], row["path"] = job.parent.name, job.name, str(job)
        rows.append(row)
    return pd.DataFrame(rows)


def table1(df: pd.DataFrame) -> pd.DataFrame:
    """Table I from the pih/mmpih jobs tested in their own world: ours, the paper's, CIs."""
    sel = df[(df["study"] == "table1") & df["task"].isin(["pih", "mmpih"])]
    out = []
    for (task, ratio), g in sel.groupby(["task", "chamfer_ratio"], sort=False):
        row = {"task": task, "chamfer_ratio": ratio}
        for method in ("base", "robust"):
            m = g[g["method"] == method]
            k, n = int(m["success"].sum()), int(m["trials"].sum())
            lo, hi = wilson(k, n)
            row.update(
                {
                    f"{method}": f"{k}/{n}" if n else "",
                    f"{method}_rate": k / n if n else math.nan,
                    f"{method}_lo": lo,
                    f"{method}_hi": hi,
                    f"{method}_wall_s": float(m["wall_s"].sum()),
                }
            )
        paper = PAPER_TABLE1.get((task, round(float(ratio), 3)))
        row["paper_base"] = f"{paper[0]}/20" if paper else ""
        row["paper_robust"] = f"{paper[1]}/20" if paper else ""
        out.append(row)
    order = {key: i for i, key in enumerate(PAPER_TABLE1)}
    table = pd.DataFrame(out)
    if table.empty:
        return table
    table["_order"] = [
        order.get((t, round(float(r), 3)), 99)
        for t, r in zip(table["task"], table["chamfer_ratio"], strict=True)
    ]
    return (
        table.sort_values(["_order", "task", "chamfer_ratio"], ascending=[True, True, False])
        .drop(columns="_order")
        .reset_index(drop=True)
    )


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


def table1_views(table: pd.DataFrame) -> tuple[pd.DataFrame, str]:
    """The printable Table I (CSV/Markdown) and its LaTeX."""

    def ci(m):
        return [
            f"[{lo:.2f}, {hi:.2f}]" if not math.isnan(lo) else ""
            for lo, hi in zip(table[f"{m}_lo"], table[f"{m}_hi"], strict=True)
        ]

    view = pd.DataFrame(
        {
            "Task": table["task"],
            "Chamfer-to-peg ratio": table["chamfer_ratio"],
            "Base DMP (ours)": table["base"],
            "95% CI base": ci("base"),
            "Robust DMP (ours)": table["robust"],
            "95% CI robust": ci("robust"),
            "Base DMP (paper)": table["paper_base"],
            "Robust DMP (paper)": table["paper_robust"],
        }
    )
    tex = [
        "\\begin{tabular}{llcccc}",
        "\\toprule",
        "Task & Ratio & Base (ours) & Robust (ours) & Base (paper) & Robust (paper) \\\\",
        "\\midrule",
    ]
    for _, row in view.iterrows():
        tex.append(
            f"{row['Task']} & {row['Chamfer-to-peg ratio']:.3f} & "
            f"{row['Base DMP (ours)']} {row['95% CI base']} & "
            f"{row['Robust DMP (ours)']} {row['95% CI robust']} & "
            f"{row['Base DMP (paper)']} & {row['Robust DMP (paper)']} \\\\"
        )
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


def _targets(t1: pd.DataFrame) -> list[str]:
    """The reproduction targets, each marked met or not with the numbers behind it."""
    k = {m: [int(v.split("/")[0]) if v else -1 for v in t1[m]] for m in ("base", "robust")}
    rows = [f"{t} {r:g}" for t, r in zip(t1["task"], t1["chamfer_ratio"], strict=True)]
    declines = all(
        all(a >= b for a, b in zip(g["base_rate"], g["base_rate"][1:], strict=False))
        and len(set(g["base_rate"])) > 1
        for _, g in t1.groupby("task", sort=False)
    )
    checks = [
        ("robust >= 17/20 on every row", all(r >= 17 for r in k["robust"])),
        (
            "robust > base on every row",
            all(r > b for r, b in zip(k["robust"], k["base"], strict=True)),
        ),
        ("base declines as the chamfer shrinks (within each task)", declines),
    ]
    lines = ["Targets (from the paper's trend):", ""]
    for text, ok in checks:
        lines.append(f"- {'met' if ok else 'NOT met'}: {text}")
    lines.append(
        "- rows: "
        + "; ".join(
            f"{row} base {b} robust {r}"
            for row, b, r in zip(rows, t1["base"], t1["robust"], strict=True)
        )
    )
    return [*lines, ""]


def _write(path: Path, text: str) -> None:
    checkpoint.atomic_write_bytes(path, text.encode())


def _csv(df: pd.DataFrame) -> str:
    buf = io.StringIO()
    df.to_csv(buf, index=False)
    return buf.getvalue()


def _figures(df: pd.DataFrame, out: Path, maps: Path | None) -> list[str]:
    figs = out / "figures"
    made = []
    for _, row in df.iterrows():
        curve = pd.read_csv(Path(row["path"]) / "curve.csv")
        stem = figs / "curves" / f"{row['sweep']}__{row['job']}"
        made += plots.save(plots.learning_curve(curve, f"{row['sweep']}/{row['job']}"), stem)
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
    table1_jobs = df[(df["study"] == "table1") & df["task"].isin(["pih", "mmpih"])]
    for (task, ratio), g in table1_jobs.groupby(["task", "chamfer_ratio"]):
        trials = {
            m: pd.read_csv(Path(g[g["method"] == m]["path"].iloc[0]) / "trials.csv")
            for m in ("base", "robust")
            if (g["method"] == m).any()
        }
        made += plots.save(plots.success_scatter(trials), figs / f"trials_{task}_{ratio:g}")
        if maps is not None:
            grids = {}
            for m in trials:
                job = g[g["method"] == m].iloc[0]
                csv = maps / f"{job['sweep']}__{job['job']}.csv"
                if csv.exists():
                    grids[m] = pd.read_csv(csv)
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


def report(paths, out: str | Path = "results/report", maps: str | Path | None = None) -> dict:
    """Write every table and figure for the job folders under ``paths`` into ``out``."""
    out = Path(out)
    df = collect(paths)
    if df.empty:
        raise ValueError(f"no finished job folders under {', '.join(map(str, paths))}")
    _write(out / "jobs.csv", _csv(df))
    written = {"jobs": len(df)}
    t1 = table1(df)
    lines = ["# mcexp report", "", f"{len(df)} job folders.", "", *_times(df), ""]
    if not t1.empty:
        view, tex = table1_views(t1)
        _write(out / "table1.csv", _csv(t1))
        _write(out / "table1.md", _markdown(view))
        _write(out / "table1.tex", tex)
        lines += ["## Table I (simulation)", "", _markdown(view), *_targets(t1)]
        written["table1_rows"] = len(t1)
    for name, table in (("friction", friction_table(df)), ("stability", stability_table(df))):
        if not table.empty:
            _write(out / f"{name}.csv", _csv(table))
            _write(out / f"{name}.md", _markdown(table))
            lines += [f"## {name.capitalize()} study", "", _markdown(table)]
            written[name] = len(table)
    figures = _figures(df, out, None if maps is None else Path(maps))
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

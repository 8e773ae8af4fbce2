"""The report's folder: ``report.md`` section by section, each table beside it as CSV,
Markdown and LaTeX, and the figures.

Table I aggregates job folders (pandas): per (task, chamfer ratio) and method the success
counts of every training seed (median, min–max), the counts pooled over seeds with a Wilson
95 % interval, and the paired exact McNemar test of robust against base on the same test
trials, beside the paper's numbers.  The headline table is the paper's model (pose error on
the target pose, ``frame="target"``); jobs trained and tested with the error on the bore
entrance get a second table.  Also the friction cross-test and the stability study when their
jobs are among the inputs, every learning curve, the friction-cone regions, squeeze forces
and trajectories, success scatters and success maps, and in ``report.md`` the targets, the
flat training curves and the wall times.

With a transfer folder (written by ``mcexp transfer``) the report also tests the policies'
transfer: Table I in the proxy world (``trials_proxy.csv``: sim beside proxy per method,
base, robust and robust_dr, the paired McNemar tests in the proxy, the cost of domain
randomisation, the paper's real-world numbers), the friction cross-test in the proxy, and the
one-at-a-time gap sensitivity (``gaps.csv``: which range hurts which policy, ``gaps.png``).
None of it simulates.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd

from mcexp.analysis import plots, predictions_section
from mcexp.analysis.plots import reality_gap, success
from mcexp.analysis.report.collect import collect, read_best, read_transfer
from mcexp.analysis.report.figures import job_figures
from mcexp.analysis.report.tables import (
    PAPER_REAL,
    PAPER_TABLE1,
    friction_proxy_table,
    friction_table,
    gap_table,
    proxy_table,
    stability_table,
    table1,
    table1_jobs,
)
from mcexp.analysis.report.targets import flat_jobs, gap_worst, proxy_targets, table1_targets
from mcexp.analysis.report.views import (
    friction_proxy_view,
    gap_view,
    markdown,
    proxy_views,
    table1_views,
)
from mcexp.experiment import checkpoint
from mcexp.experiment.jobfolder import write_csv

__all__ = ["ENTRANCE", "HEADLINE", "report"]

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


def _write(path: Path, text: str) -> None:
    checkpoint.atomic_write_bytes(path, text.encode())


def _times(df: pd.DataFrame) -> list[str]:
    """Elapsed time of each sweep (first job start to last job end) and its summed job time."""
    lines = ["| sweep | jobs | elapsed (min) | summed job time (min) |", "|---|---|---|---|"]
    for sweep, g in df.groupby("sweep"):
        elapsed = math.nan
        if "finished_at" in g and g["finished_at"].notna().all():
            elapsed = (g["finished_at"].max() - (g["finished_at"] - g["wall_s"]).min()) / 60
        lines.append(f"| {sweep} | {len(g)} | {elapsed:.1f} | {g['wall_s'].sum() / 60:.1f} |")
    return lines


def stage_times(paths, maps: Path | None) -> list[str]:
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


def _table1_section(t1: pd.DataFrame, out: Path, name: str, title: str) -> list[str]:
    """A Table I's files (``name``.csv/.md/.tex) and its report.md section."""
    view, tex = table1_views(t1)
    write_csv(out / f"{name}.csv", t1)
    _write(out / f"{name}.md", markdown(view))
    _write(out / f"{name}.tex", tex)
    return [f"## {title}", "", SEEDS_NOTE, "", markdown(view)]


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


def _proxy_section(df: pd.DataFrame, trials: pd.DataFrame, world: dict, out: Path):
    """The proxy Table I's files and its report.md section; the table."""
    pt = proxy_table(df, trials)
    lines = [f"## {PROXY}", "", PROXY_NOTE.format(ranges=_ranges_text(world)), ""]
    if pt.empty:
        return pt, [*lines, "No Table I jobs with frame target among the inputs.", ""]
    view, tex = proxy_views(pt)
    write_csv(out / "table1_proxy.csv", pt)
    _write(out / "table1_proxy.md", markdown(view))
    _write(out / "table1_proxy.tex", tex)
    return pt, [*lines, markdown(view), *proxy_targets(pt)]


def _gap_section(df: pd.DataFrame, gaps: pd.DataFrame | None, out: Path):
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
    _write(out / "gaps.md", markdown(gap_view(table)))
    figures = plots.save(
        reality_gap.gap_bars(mine, rows=list(PAPER_TABLE1), real=PAPER_REAL), out / "gaps"
    )
    lines += [GAPS_NOTE, "", "The two ranges that hurt each policy most (ties listed too):", ""]
    return figures, [*lines, *gap_worst(mine), ""]


def _calibration_section(df, t1, pt, calibration, uncalibrated, out: Path, written) -> list[str]:
    """The calibration and the predictions (:mod:`mcexp.analysis.predictions_section`): files under
    ``out/predictions`` and report.md lines."""
    best = read_best(calibration)
    before = collect(uncalibrated) if uncalibrated else None
    lines, tables = predictions_section.section(df, t1, pt, best, before)
    for name, table in tables.items():
        write_csv(out / "predictions" / f"{name}.csv", table)
    written["predictions"] = len(tables)
    return lines


def _friction_proxy_section(df: pd.DataFrame, trials: pd.DataFrame, out: Path) -> list[str]:
    """The friction cross-test in sim and in the proxy: files and report.md lines."""
    table = friction_proxy_table(df, trials)
    view = friction_proxy_view(table)
    write_csv(out / "friction_proxy.csv", table)
    _write(out / "friction_proxy.md", markdown(view))
    n = set(table["sim_n"]) | set(table["proxy_n"].dropna())
    per = f"{int(n.pop())}" if len(n) == 1 else "the cell's"
    return [
        "### Friction cross-test in the proxy world",
        "",
        FRICTION_PROXY_NOTE.format(n=per),
        "",
        markdown(view),
    ]


def _study_sections(df: pd.DataFrame, proxy, out: Path, written: dict) -> list[str]:
    """The friction cross-test (in the proxy too, with ``proxy``) and the stability study:
    files and report.md lines."""
    lines = []
    for name, table in (("friction", friction_table(df)), ("stability", stability_table(df))):
        if not table.empty:
            write_csv(out / f"{name}.csv", table)
            _write(out / f"{name}.md", markdown(table))
            lines += [f"## {name.capitalize()} study", "", markdown(table)]
            written[name] = len(table)
            if name == "friction" and proxy is not None:
                lines += _friction_proxy_section(df, proxy[0], out)
    return lines


def _headline(t1: pd.DataFrame, out: Path, written: dict) -> tuple[list[str], list[Path]]:
    """Table I of the target frame: files, report.md lines with its targets, its figure."""
    if t1.empty:
        return [f"## {HEADLINE}", "", "No Table I jobs with frame target among the inputs.", ""], []
    lines = [*_table1_section(t1, out, "table1", HEADLINE), *table1_targets(t1)]
    made = plots.save(success.table1_seeds(t1, HEADLINE), out / "figures" / "table1_seeds")
    written["table1_rows"] = len(t1)
    return lines, made


def _entrance(df: pd.DataFrame, out: Path, written: dict) -> tuple[list[str], list[Path]]:
    """Table I of the entrance frame (where it has jobs): files, report.md lines, figure."""
    entrance = table1(df, "entrance")
    if entrance.empty:
        return [], []
    lines = [*_table1_section(entrance, out, "table1_entrance", ENTRANCE), ENTRANCE_NOTE, ""]
    made = plots.save(
        success.table1_seeds(entrance, ENTRANCE), out / "figures" / "table1_seeds_entrance"
    )
    written["table1_entrance_rows"] = len(entrance)
    return lines, made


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
    times = [*_times(df), *stage_times(paths, maps)]
    lines = ["# mcexp report", "", f"{len(df)} job folders.", "", *times, ""]
    t1 = table1(df, "target")
    section, figures = _headline(t1, out, written)
    lines += section
    pt = None
    if proxy is not None:
        trials, gaps, summary = proxy
        pt, section = _proxy_section(df, trials, summary.get("world", {}), out)
        written["proxy_rows"] = len(pt)
        made, gap_lines = _gap_section(df, gaps, out)
        lines += [*section, *gap_lines]
        figures += made
        written["gap_figures"] = len(made)
    section, made = _entrance(df, out, written)
    lines += section
    figures += made
    lines += _calibration_section(df, t1, pt, calibration, uncalibrated, out, written)
    lines += flat_jobs(df)
    lines += _study_sections(df, proxy, out, written)
    figures = [str(f) for f in figures] + job_figures(df, out, maps)
    lines += ["## Figures", ""] + [
        f"- `{Path(f).relative_to(out)}`" for f in figures if f.endswith(".png")
    ]
    _write(out / "report.md", "\n".join(lines) + "\n")
    written["figures"] = len(figures)
    return written

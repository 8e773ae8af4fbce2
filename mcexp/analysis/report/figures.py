"""The report's figures: which jobs each figure of :mod:`mcexp.analysis.plots` draws, read from
their folders, and where it is saved (``figures/`` under the report's folder): every learning
curve, the friction-cone region, the friction and stability studies' squeeze forces and
trajectories, and per Table I row the success scatter and the success map of one seed."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pandas as pd

from mcexp.analysis import plots
from mcexp.analysis.plots import mechanics, success, training
from mcexp.analysis.report.collect import with_defaults
from mcexp.analysis.report.tables import table1_jobs
from mcexp.core.paper import FRICTION_CLAIM, METHODS, STABILITY_CLAIM, successes
from mcexp.core.params import TASKS
from mcexp.experiment.jobfolder import read_curve, read_nominal, read_trials

__all__ = ["PATH_KEYS", "job_figures", "policy_figures"]

PATH_KEYS = {"u": "controls", "z": "z", "pivots": "pivots"}
"""What :func:`mcexp.analysis.mechanics.trajectories` draws, from a job's nominal rollout."""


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


def _curves(df: pd.DataFrame, figs: Path) -> list[Path]:
    """Every trained job's learning curve, ``figs/curves/<sweep>__<job>`` (an untrained
    method's curve has no row: no figure)."""
    made = []
    for _, row in df.iterrows():
        curve = read_curve(row["path"])
        if curve.empty:
            continue
        stem = figs / "curves" / _stem(f"{row['sweep']}__{row['job']}")
        made += plots.save(
            training.learning_curve(curve, _job_title(row), flat=bool(row["flat_curve"])),
            stem,
        )
    return made


def _studies(df: pd.DataFrame, figs: Path) -> list[Path]:
    """The friction-cone region, then the friction and the stability studies' policies."""
    pih = TASKS["pih"]
    made = plots.save(
        mechanics.friction_region(
            [0.6, 0.05], r=pih.r, half_width=pih.grasp / 2, half_height=pih.grasp_height / 2
        ),
        figs / "friction_region",
    )
    own = df[(df["study"] == "friction") & (df["eval_mu"] == df["mu"])]
    if not own.empty:
        # one seed's pair (the first): two policies' pads per figure stay readable, and the
        # tables pool every seed
        if "seed" in own:
            own = own[own["seed"] == own["seed"].min()]
        made += policy_figures(
            own,
            lambda r: f"DMP_{r['mu']:g}" + (f", seed {int(r['seed'])}" if "seed" in r else ""),
            figs / "friction",
            {"squeeze": FRICTION_CLAIM},
        )
    thin = df[df["study"] == "stability"]
    if not thin.empty:
        made += policy_figures(
            thin,
            lambda r: "DMP_st" if r["alpha4"] > 0 else "DMP_unst",
            figs / "stability",
            {"trajectories": STABILITY_CLAIM},
        )
    return made


def _table1_rows(df: pd.DataFrame, figs: Path, maps: Path | None) -> list[Path]:
    """Per target-frame Table I row the success scatter of each method's first seed and,
    with ``maps``, their success maps."""
    made = []
    for (task, ratio), g in table1_jobs(df, "target").groupby(["task", "chamfer_ratio"]):
        jobs = _first_seed(g)
        if not jobs:  # the row's jobs are other methods' (straight, spiral): no base or robust
            continue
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
    return made


def job_figures(df: pd.DataFrame, out: Path, maps: Path | None) -> list[str]:
    """Every figure of the jobs ``df`` under ``out/figures`` (success maps from the folder
    ``maps`` written by ``mcexp maps``); the files written."""
    figs = out / "figures"
    df = with_defaults(df)
    made = [*_curves(df, figs), *_studies(df, figs), *_table1_rows(df, figs, maps)]
    return [str(p) for p in made]


def policy_figures(jobs: pd.DataFrame, label, stem: Path, claims: dict[str, str]) -> list[Path]:
    """Squeeze force and trajectories of each job's policy at the estimated pose, read from
    its ``nominal.npz``; ``claims``: the paper's finding under the title of the ``squeeze``
    or ``trajectories`` figure."""
    forces, paths = {}, {}
    for _, row in jobs.iterrows():
        nominal = read_nominal(row["path"])
        forces[label(row)] = (nominal["time"], nominal["normal_force"])
        paths[label(row)] = {k: nominal[v] for k, v in PATH_KEYS.items()}
    return plots.save(
        mechanics.squeeze_forces(forces, paper=claims.get("squeeze", "")),
        stem.with_name(stem.name + "_squeeze"),
    ) + plots.save(
        mechanics.trajectories(paths, paper=claims.get("trajectories", "")),
        stem.with_name(stem.name + "_trajectories"),
    )

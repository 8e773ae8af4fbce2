"""Finding finished job folders and reading them into the report's jobs table (one row per
job), and reading the other folders the report takes: ``mcexp transfer``'s and ``mcexp
calibration``'s.

:func:`read_job` and :func:`read_curve` are the only places the report opens a job's own
files by name (``trials.csv`` and ``nominal.npz`` come through
:mod:`mcexp.experiment.jobfolder`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
from omegaconf import DictConfig, OmegaConf

from mcexp.experiment.jobfolder import find_jobs
from mcexp.experiment.train import FLAT, improvement

__all__ = [
    "LEGACY_FRAME",
    "collect",
    "job_label",
    "read_best",
    "read_curve",
    "read_job",
    "read_transfer",
    "with_defaults",
]

LEGACY_FRAME = "entrance"
"""The frame of job folders written before ``metrics.json`` recorded one."""


def read_job(job: Path) -> tuple[dict, DictConfig]:
    """A finished job folder's ``metrics.json`` and ``config.yaml``."""
    return json.loads((job / "metrics.json").read_text()), OmegaConf.load(job / "config.yaml")


def read_curve(job: str | Path) -> pd.DataFrame:
    """A job folder's ``curve.csv`` (one row per update)."""
    return pd.read_csv(Path(job) / "curve.csv")


def _improvement(job: Path) -> float:
    """:func:`mcexp.experiment.train.improvement` of a job's ``curve.csv`` (older ones lack
    ``best_total``: the best mean policy so far stands in)."""
    if not (job / "curve.csv").exists():
        return math.nan
    curve = read_curve(job)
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
        m, cfg = read_job(job)
        row = {k: v for k, v in m.items() if not isinstance(v, dict)}
        row.update({f"final_{k}": v for k, v in m.get("final_cost", {}).items()})
        row["alpha4"] = float(cfg.cost.alpha[3])
        row["uncertainty"] = str(cfg.uncertainty.name)
        row["eval_mu"] = m.get("eval_mu", m.get("mu"))
        row["study"] = m.get("study", "table1")
        row["frame"] = m.get("frame", LEGACY_FRAME)
        if "flat_curve" not in m:
            row["improvement"] = _improvement(job)
            row["flat_curve"] = bool(row["improvement"] < FLAT)
        row["sweep"], row["job"], row["path"] = job.parent.name, job.name, str(job)
        rows.append(row)
    return pd.DataFrame(rows)


def with_defaults(df: pd.DataFrame) -> pd.DataFrame:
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


def job_label(job: pd.Series) -> str:
    """A row of the jobs table as lists name it: ``sweep/job``, or what it is where the
    table has no folders."""
    if "sweep" in job and "job" in job and isinstance(job["job"], str):
        return f"{job['sweep']}/{job['job']}"
    return f"{job['task']} {job['chamfer_ratio']:g} {job['method']} seed {job['seed']}"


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


def read_best(calibration: str | Path | None) -> dict | None:
    """``best.json`` of a folder written by ``mcexp calibration`` (None without a folder)."""
    if calibration is None:
        return None
    path = Path(calibration) / "best.json"
    if not path.exists():
        raise ValueError(f"no best.json in {calibration}: run mcexp calibration")
    return json.loads(path.read_text())

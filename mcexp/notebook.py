"""Helpers for the notebooks and the book: where results live, and small stand-in runs.

Notebooks read the aggregated results under ``results/`` (``MCEXP_RESULTS`` overrides the
folder).  Where a sweep is absent they run a small configuration of the same stage into a
cache folder and say so, so every notebook runs on its own.  The helpers that read job folders
refuse a damaged file as the commands do: one line naming it and what is wrong, and exit
status 2 (:func:`mcexp.experiment.jobfolder.refusing_damage`).
"""

from __future__ import annotations

import os
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

import pandas as pd
import yaml

from mcexp.experiment.jobfolder import find_jobs, read_metrics, refusing_damage
from mcexp.experiment.provenance import made_by

__all__ = [
    "BASELINES",
    "DRAKE_SMALL",
    "SMALL",
    "TERMINAL",
    "baselines",
    "by_method",
    "calibration_results",
    "convergence",
    "coverage",
    "drake_results",
    "fidelity",
    "project_root",
    "results_dir",
    "sensitivity_results",
    "shown",
    "stamp_figures",
    "success_maps",
    "sweep",
    "terminal_study",
    "transferred",
    "trial_video",
    "validation",
]

SMALL = [
    "optimizer.popsize=6",
    "budget.updates=4",
    "method.scenarios=4",
    "policy.n_basis=4",
    "eval.trials=6",
]
"""Overrides of the stand-in runs: seconds instead of minutes."""


def project_root() -> Path:
    return Path(__file__).resolve().parents[1]


def results_dir() -> Path:
    """``$MCEXP_RESULTS`` or the project's ``results/``."""
    return Path(os.environ.get("MCEXP_RESULTS", project_root() / "results"))


def shown(path: str | os.PathLike) -> str:
    """``path`` as a page may print it, without this machine's folders: relative to the
    results folder (``results/…``), the notebooks' cache (``<cache>/…``) or the project."""
    path = Path(path).resolve()
    for base, name in (
        (results_dir(), "results"),
        (_cache(), "<cache>"),
        (project_root(), "."),
    ):
        try:
            return str(Path(name) / path.relative_to(Path(base).resolve()))
        except ValueError:
            continue
    return path.name


def _stage_args(stage: str) -> list[str]:
    stages = yaml.safe_load((project_root() / "dvc.yaml").read_text())["stages"]
    return [
        a for a in shlex.split(stages[stage]["cmd"])[3:] if not a.startswith("hydra.sweep.dir=")
    ]


def sweep(stage: str) -> Path:
    """The folder of a dvc experiment stage's sweep (``pih``, ``mmpih``, ``friction``,
    ``stability``); runs a small version of it when the results are absent."""
    path = results_dir() / stage
    if find_jobs([path]):
        print(f"results: {shown(path)}")
        return path
    cache = _cache() / stage
    if not find_jobs([cache]):
        subprocess.run(
            [
                sys.executable,
                "-m",
                "mcexp",
                *_stage_args(stage),
                *SMALL,
                f"hydra.sweep.dir={cache}",
            ],
            check=True,
            capture_output=True,
            cwd=project_root(),
        )
    print(
        f"{shown(path)} is absent: ran a small configuration instead ({' '.join(SMALL)}) "
        f"into {shown(cache)}; run `make repro` for the full results"
    )
    return cache


def _cache() -> Path:
    return Path(
        os.environ.get("MCEXP_NOTEBOOK_CACHE", Path(tempfile.gettempdir()) / "mcexp-notebooks")
    )


TRANSFERRED = ("pih", "mmpih", "pih_dr", "mmpih_dr", "friction")
"""The sweeps the ``transfer`` stage tests in the proxy world."""


def transferred() -> tuple[Path, list[Path]]:
    """``(transfer folder, its sweeps)``: ``results/transfer`` (the proxy world's trials and
    gaps of :data:`TRANSFERRED`), or, where it is absent, ``python -m
    mcexp.studies.transfer --gaps`` run on the sweeps at hand (small stand-ins where those
    are absent too)."""
    from mcexp.studies.transfer import TRIALS

    path = results_dir() / "transfer"
    sweeps = [sweep(stage) for stage in TRANSFERRED]
    if (path / TRIALS).exists() and (path / "gaps.csv").exists():
        print(f"results: {shown(path)}")
        return path, sweeps
    cache = _cache() / "transfer"
    if not (cache / "gaps.csv").exists():
        subprocess.run(
            [sys.executable, "-m", "mcexp.studies.transfer", *map(str, sweeps), "--gaps"]
            + ["--out", str(cache)],
            check=True,
            capture_output=True,
            cwd=project_root(),
        )
    print(
        f"{shown(path)} is absent: tested the sweeps above in the proxy world into {shown(cache)}"
    )
    return cache, sweeps


@refusing_damage("mcexp.notebook.by_method")
def by_method(folder: Path, **where) -> dict[str, Path]:
    """Job folders under ``folder`` keyed by ``method``, among those whose metrics match
    ``where`` (e.g. ``chamfer_ratio=0.128, seed=0``: one training seed's policies).

    Raises ``ValueError`` where more than one job of a method matches (Table I trains every
    cell with several seeds: pass ``seed=``).
    """
    found: dict[str, list[Path]] = {}
    for job in find_jobs([folder]):
        metrics = read_metrics(job).to_json()  # an older folder's upgraded: same keys
        if all(metrics.get(k) == v for k, v in where.items()):
            found.setdefault(metrics["method"], []).append(job)
    several = {m: jobs for m, jobs in found.items() if len(jobs) > 1}
    if several:
        names = "; ".join(f"{m}: {', '.join(j.name for j in jobs)}" for m, jobs in several.items())
        raise ValueError(
            f"several jobs per method under {folder} match {where} ({names}); narrow it, "
            "e.g. seed=0"
        )
    return {m: jobs[0] for m, jobs in sorted(found.items())}


@refusing_damage("mcexp.notebook.success_maps")
def success_maps(jobs: dict[str, Path]) -> dict:
    """Each job's success map: read from the ``maps`` stage's folder (``results/maps``),
    computed on the stage's own grid (:data:`mcexp.studies.maps.GRID`) where it is absent."""
    from mcexp.studies.maps import GRID, success_grid

    out, computed = {}, []
    for name, job in jobs.items():
        csv = results_dir() / "maps" / f"{Path(job).parent.name}__{Path(job).name}.csv"
        if csv.exists():
            out[name] = pd.read_csv(csv)
        else:
            out[name] = success_grid(job, GRID)
            computed.append(name)
    where = shown(results_dir() / "maps")
    print(
        f"maps: {where}"
        if not computed
        else f"maps of {', '.join(computed)} absent from {where}: computed on the same grid"
    )
    return out


@refusing_damage("mcexp.notebook.trial_video")
def trial_video(job: str | Path, trial: int, path: str | Path, width=320, height=240) -> Path:
    """A video of test trial ``trial`` of a job, rendered from its saved frames (no
    simulation; ``mcexp upgrade`` adds them to a folder from before jobs saved them)."""
    from mcexp.experiment.jobfolder import FPS, read_frames
    from mcexp.experiment.replay import load_job
    from mcexp.sim.render import render_saved, save_video

    frames = read_frames(job)
    video = render_saved(load_job(job)[1], frames, trial, width=width, height=height)
    return save_video(path, video, fps=FPS)


def fidelity() -> pd.DataFrame:
    """The timestep study's summary: ``results/fidelity/summary.csv``, or where absent a small
    run (two random DMPs, four trials) into the notebooks' cache."""
    path = results_dir() / "fidelity" / "summary.csv"
    if path.exists():
        print(f"results: {shown(path)}")
        return pd.read_csv(path)
    cache = _cache() / "fidelity"
    if not (cache / "summary.csv").exists():
        subprocess.run(
            [sys.executable, "-m", "mcexp.studies.fidelity", "--random", "2", "--trials", "4"]
            + ["--out", str(cache)],
            check=True,
            capture_output=True,
            cwd=project_root(),
        )
    print(f"{shown(path)} is absent: ran two random DMPs on four trials into {shown(cache)}")
    return pd.read_csv(cache / "summary.csv")


def convergence() -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """The convergence study's tables ``(per_job_rule, curves, summary)``:
    ``results/convergence``, or where absent the study of the stand-in pih sweep (a few
    updates) into the notebooks' cache."""
    folder = results_dir() / "convergence"
    if (folder / "summary.csv").exists():
        print(f"results: {shown(folder)}")
    else:
        cache = _cache() / "convergence"
        if not (cache / "summary.csv").exists():
            subprocess.run(
                [sys.executable, "-m", "mcexp.studies.convergence", str(sweep("pih"))]
                + ["--out", str(cache)],
                check=True,
                capture_output=True,
                cwd=project_root(),
            )
        print(f"{shown(folder)} is absent: the study of the stand-in pih sweep, {shown(cache)}")
        folder = cache
    names = ("convergence", "curves", "summary")
    return tuple(pd.read_csv(folder / f"{name}.csv") for name in names)


BASELINES = ("pih", "mmpih", "pih_dr", "mmpih_dr")
"""The sweeps of the ``baselines`` stage that a stand-in runs small where they are absent
(``cmaes`` joins them where it is present)."""


def _with_cmaes(stages) -> list[str]:
    """The folders of ``stages`` (stand-ins where absent) and ``results/cmaes`` where present
    (its stage is two sweeps: no stand-in)."""
    folders = [str(sweep(stage)) for stage in stages]
    cmaes = results_dir() / "cmaes"
    return folders + ([str(cmaes)] if find_jobs([cmaes]) else [])


def _study(stage: str, args: list[str], what: str, marker: str) -> Path:
    """``results/<stage>`` where it holds ``marker``; otherwise ``python -m ARGS --out
    <cache>/<stage>`` run once into the notebooks' cache, saying so (``what``: what ran)."""
    folder = results_dir() / stage
    if (folder / marker).exists():
        print(f"results: {shown(folder)}")
        return folder
    cache = _cache() / stage
    if not (cache / marker).exists():
        _stand_in([*args, "--out", str(cache)])
    print(f"{shown(folder)} is absent: {what}, into {shown(cache)}")
    return cache


def baselines() -> dict:
    """``mcexp baselines``' tables (``table``, ``jobs``, ``feedback``, ``feedback_summary``)
    and its ``notes``: from ``results/baselines``, or where absent the command on the sweeps
    of :data:`BASELINES` (stand-ins where those are absent too) and ``results/cmaes``."""
    import json

    sweeps = _with_cmaes(BASELINES)
    folder = _study(
        "baselines",
        ["mcexp.analysis.baselines", *sweeps],
        "compared the sweeps above",
        "baselines.json",
    )
    out = {
        name: pd.read_csv(folder / f"{stem}.csv")
        for name, stem in (
            ("table", "baselines"),
            ("jobs", "baselines_jobs"),
            ("feedback", "feedback"),
            ("feedback_summary", "feedback_summary"),
        )
    }
    out["notes"] = json.loads((folder / "baselines.json").read_text())["notes"]
    return out


def validation() -> pd.DataFrame:
    """``mcexp validation``'s curves: ``results/validation/validation.csv``, or where absent
    the study of the robust jobs of the pih, mmpih and cmaes sweeps at hand."""
    sweeps = _with_cmaes(("pih", "mmpih"))
    folder = _study(
        "validation",
        ["mcexp.studies.validation", *sweeps, "--method", "robust"],
        "replayed the robust jobs' incumbents of the sweeps above",
        "validation.csv",
    )
    return pd.read_csv(folder / "validation.csv")


EXPLORATION = ("pih_rl", "mmpih_rl", "pih_rl_x10", "mmpih_rl_x10")
"""The PPO sweeps of the ``exploration`` stage."""


def exploration() -> pd.DataFrame | None:
    """``mcexp exploration``'s episodes (``results/exploration/episodes.csv``), or where
    absent the study, 2 exploring episodes a pose, of the PPO jobs of the sweeps of
    :data:`EXPLORATION` at hand (PPO has no small stand-in: it needs the rl extra); None,
    saying so, where there are none."""
    folder = results_dir() / "exploration"
    sweeps = [str(results_dir() / s) for s in EXPLORATION if find_jobs([results_dir() / s])]
    if not (folder / "episodes.csv").exists() and not sweeps:
        print(
            f"{shown(folder)} is not in this build and no PPO sweep is (make install RL=1, "
            "then dvc repro exploration): this section shows no PPO episodes"
        )
        return None
    folder = _study(
        "exploration",
        ["mcexp.studies.exploration", *sweeps, "--draws", "2"],
        "priced the PPO jobs of the sweeps above, 2 exploring episodes a pose",
        "episodes.csv",
    )
    return pd.read_csv(folder / "episodes.csv")


TERMINAL = ("pih", "mmpih", "pih_paper", "mmpih_paper")
"""The sweeps of the ``terminal`` stage: Table I under the default cost and under the paper's."""


def terminal_study() -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """``mcexp terminal``'s tables ``(terminal, rules, basins)``: from ``results/terminal``,
    or where absent the study of the sweeps of :data:`TERMINAL` (stand-ins where those are
    absent too)."""
    from mcexp.studies import terminal

    sweeps = [str(sweep(stage)) for stage in TERMINAL]
    folder = _study(
        "terminal",
        ["mcexp.studies.terminal", *sweeps],
        "priced the sweeps above under each terminal cost",
        "terminal.csv",
    )
    return terminal.read(folder)


DRAKE_SMALL = ["--grid", "5", "--tilts", "1", "--trials", "10", "--workers", "1"]
"""The size of the Drake stand-in: 5 offsets at zero tilt, 10 calibration poses per row."""


def drake_results() -> dict | None:
    """``mcexp drake``'s tables (:func:`mcexp.studies.crosssim.read`): from ``results/drake``,
    or where absent and the drake extra is installed a small run of the command
    (:data:`DRAKE_SMALL`) on the pih and mmpih sweeps at hand (stand-ins where those are
    absent too); None, saying so, where neither is possible."""
    import importlib.util

    from mcexp.studies import crosssim

    folder = results_dir() / "drake"
    if not (folder / "drake.json").exists() and importlib.util.find_spec("pydrake") is None:
        print(
            f"{shown(folder)} is not in this build and the drake extra is not installed "
            "(make install DRAKE=1, then dvc repro drake): this page shows no Drake results"
        )
        return None
    sweeps = [] if (folder / "drake.json").exists() else [str(sweep(s)) for s in ("pih", "mmpih")]
    folder = _study(
        "drake",
        ["mcexp.studies.crosssim", *sweeps, *DRAKE_SMALL],
        f"ran a small Drake check ({' '.join(DRAKE_SMALL)}) of the sweeps above",
        "drake.json",
    )
    return crosssim.read(folder)


def coverage(jobs: pd.DataFrame) -> str:
    """What a Table I page shows of the paper's rows: which (task, chamfer) rows have both
    methods among ``jobs`` (the report's :func:`~mcexp.analysis.report.collect.collect`), with how
    many seeds, and which rows are missing."""
    from mcexp.core.paper import TABLE1_ROWS

    sel = jobs[jobs["method"].isin(["base", "robust"])] if "method" in jobs else jobs.iloc[:0]
    shown_rows, missing = [], []
    for task, ratio in TABLE1_ROWS:
        cell = sel[(sel["task"] == task) & ((sel["chamfer_ratio"] - ratio).abs() < 1e-9)]
        if set(cell["method"]) >= {"base", "robust"}:
            seeds = cell.groupby("method")["seed"].nunique().min()
            shown_rows.append(f"{task} {ratio:g} ({seeds} seed{'s' if seeds > 1 else ''})")
        else:
            missing.append(f"{task} {ratio:g}")
    text = "rows shown: " + (", ".join(shown_rows) or "none")
    return text + ("; missing from these sweeps: " + ", ".join(missing) if missing else "")


def calibration_results() -> Path:
    """For the book: the calibration folder from ``$MCEXP_RESULTS``/``results``, or where it
    is absent a ``--quick`` stand-in run into the notebooks' cache (saying so)."""
    folder = results_dir() / "calibration"
    if (folder / "best.json").exists():
        print(f"results: {shown(folder)}")
        return folder
    cache = (
        Path(
            os.environ.get("MCEXP_NOTEBOOK_CACHE", Path(tempfile.gettempdir()) / "mcexp-notebooks")
        )
        / "calibration"
    )
    if not (cache / "best.json").exists():
        subprocess.run(
            [sys.executable, "-m", "mcexp.studies.calibration", "--quick", "--out", str(cache)],
            check=True,
            capture_output=True,
            cwd=project_root(),
        )
    print(
        f"{shown(folder)} is absent: ran the quick grid instead (two values per quantity, "
        f"6 trials) into {shown(cache)}; run `dvc repro calibration` for the full grid"
    )
    return cache


def _stand_in(args: list[str]) -> None:
    """Run ``python -m ARGS`` from the project's root; its stderr's tail on failure."""
    proc = subprocess.run(
        [sys.executable, "-m", *args],
        capture_output=True,
        text=True,
        cwd=project_root(),
        check=False,
    )
    if proc.returncode:
        raise RuntimeError(proc.stderr[-2000:])


def sensitivity_results(stage: str = "sensitivity") -> dict[str, Path]:
    """For the book: the folders of ``probe.csv`` (``probe``) and of the trained sweeps
    (``trained``), from ``$MCEXP_RESULTS``/``results``; where absent, a stand-in run (the quick
    probe; the trained sweeps at :data:`mcexp.notebook.SMALL` size) into the
    notebooks' cache."""
    results = results_dir() / stage
    cache = (
        Path(
            os.environ.get("MCEXP_NOTEBOOK_CACHE", Path(tempfile.gettempdir()) / "mcexp-notebooks")
        )
        / stage
    )
    found: dict[str, Path] = {}
    if (results / "probe.csv").exists():
        print(f"results: {shown(results / 'probe.csv')}")
        found["probe"] = results
    else:
        if not (cache / "probe.csv").exists():
            _stand_in(["mcexp.studies.sensitivity", "--out", str(cache), "--quick"])
        print(
            f"{shown(results / 'probe.csv')} is absent: ran the quick probe grid instead into "
            f"{shown(cache)}; "
            "run `dvc repro sensitivity` for the full grid"
        )
        found["probe"] = cache
    sweeps = {"trained": "sensitivity", "trained_theta": "sensitivity_theta"}
    if all(find_jobs([results / name]) for name in sweeps):
        print(f"results: {shown(results / 'trained')}, {shown(results / 'trained_theta')}")
        found["trained"] = results
        return found
    for name, experiment in sweeps.items():
        if not find_jobs([cache / name]):
            _stand_in(
                [
                    "mcexp",
                    f"+experiment={experiment}",
                    "-m",
                    *SMALL,
                    f"hydra.sweep.dir={cache / name}",
                ]
            )
    print(
        f"{shown(results / 'trained')} is absent: trained a small configuration instead "
        f"({' '.join(SMALL)}) into {shown(cache)}; run `dvc repro sensitivity` for the full "
        "results"
    )
    found["trained"] = cache
    return found


def stamp_figures(page: str) -> str:
    """Stamp every figure the page ``page`` (e.g. ``notebooks/05_table1.md``) draws from here
    on with what made it: the page, the results folder it reads, the commit and the machine
    (:func:`mcexp.experiment.provenance.made_by`). Inside IPython the stamp is written just
    before the inline backend shows the cell's figures; returns the line (also printed)."""
    line = made_by(f"{page} on {shown(results_dir())}")
    try:
        from IPython import get_ipython
    except ImportError:
        return line
    shell = get_ipython()
    if shell is not None:
        callbacks = shell.events.callbacks["post_execute"]
        callbacks[:] = [c for c in callbacks if not getattr(c, "_mcexp_stamp", False)]
        stamp = _stamper(line)
        callbacks.insert(0, stamp)  # before the inline backend's flush shows and closes them
    print(f"figures on this page: {line}")
    return line


def _stamper(line: str):
    """A callback that stamps every open matplotlib figure with ``line`` (once each)."""

    def stamp_open_figures(*_args) -> None:
        import matplotlib.pyplot as plt

        from mcexp.analysis import plots

        for number in plt.get_fignums():
            plots.stamp(plt.figure(number), line)

    stamp_open_figures._mcexp_stamp = True
    return stamp_open_figures

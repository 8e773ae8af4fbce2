"""A sweep that says where it is: the Hydra callback :class:`SweepReport` (``conf/config.yaml``).

- In every job (wherever the launcher runs it: joblib's workers, submitit, SLURM) each log
  line carries the job's short name, the overrides that differ within the sweep (e.g.
  ``method=robust,seed=1``), and the job logs one line when it starts and one when it ends
  (successes, cost, updates, wall time).  At its end a job appends one JSON line to the sweep
  folder's :data:`PROGRESS` file.
- Where the sweep was started, a thread follows that file: a tqdm bar (jobs done of the
  sweep's total, elapsed, ETA) on a terminal, otherwise a log line per finished job.
- When the sweep ends, a summary table (one row per job) is printed and written as
  :data:`SUMMARY` in the sweep folder, with the command that builds the report from it.

The launcher needs nothing but a file system shared with the jobs, which every one of them
(local or a cluster's) has.
"""

from __future__ import annotations

import json
import logging
import os
import shlex
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pandas as pd
from hydra.core.hydra_config import HydraConfig
from hydra.experimental.callback import Callback
from omegaconf import DictConfig
from tqdm import tqdm

from mcexp.experiment.checkpoint import CheckpointError
from mcexp.experiment.jobfolder import read_metrics, write_csv
from mcexp.experiment.result import ResultError

__all__ = ["PROGRESS", "SUMMARY", "SweepReport", "job_name", "summary_table"]

PROGRESS = ".progress.jsonl"
"""One JSON line per finished job, appended by the job (its folder, status, wall time)."""
SUMMARY = "summary.csv"
"""The sweep's summary table, one row per job, in the sweep folder."""

SWEEP_KEYS = "MCEXP_SWEEP_KEYS"
"""Environment variable: the override keys that vary within the sweep (set by ``mcexp``)."""

log = logging.getLogger("mcexp.sweep")


def job_name(overrides: list[str], sweep_keys: list[str] | None) -> str:
    """A job's short name: its overrides whose keys vary within the sweep (all of its
    overrides when none do, ``default`` when it has none)."""
    keys = set(sweep_keys or [])
    chosen = [o for o in overrides if o.split("=", 1)[0].lstrip("+~") in keys]
    return ",".join(chosen or overrides) or "default"


def _sweep_keys() -> list[str]:
    return [k for k in os.environ.get(SWEEP_KEYS, "").split(",") if k]


def summary_table(jobs: list[dict]) -> pd.DataFrame:
    """One row per job of the progress file (``job``, ``folder``, ``status``): what its
    ``metrics.json`` says."""
    rows = []
    for job in jobs:
        row = {"job": job["job"], "status": job["status"], "folder": Path(job["folder"]).name}
        try:
            m = read_metrics(job["folder"])
        except (CheckpointError, ResultError):
            rows.append(row)
            continue
        ev = m.evaluation
        row.update(
            task=m.identity.task,
            method=m.identity.method,
            chamfer_ratio=m.setting.chamfer_ratio,
            seed=m.identity.seed,
            success=f"{ev.success}/{ev.trials}",
        )
        if ev.success_proxy is not None:
            row["success_proxy"] = f"{ev.success_proxy}/{ev.trials}"
        row.update(best_cost=m.training.best_cost, updates=m.training.updates, wall_s=m.run.wall_s)
        rows.append(row)
    return pd.DataFrame(rows)


class _Follower(threading.Thread):
    """Follows the sweep's progress file from where the sweep started it."""

    def __init__(self, path: Path, total: int | None, offset: int, bar: bool):
        super().__init__(daemon=True)
        self.path, self.total, self.offset = path, total, offset
        self.stopped = threading.Event()
        self.lines: list[dict] = []
        self.started = time.time()
        self.bar = tqdm(total=total, desc="jobs", unit="job", disable=not bar, file=sys.stderr)

    def _read(self) -> None:
        try:
            with open(self.path, "rb") as f:
                f.seek(self.offset)
                chunk = f.read()
        except OSError:
            return
        end = chunk.rfind(b"\n") + 1  # only whole lines
        self.offset += end
        for line in chunk[:end].decode().splitlines():
            try:
                row = json.loads(line)
            except ValueError:
                continue
            self.lines.append(row)
            self.bar.update(1)
            if self.bar.disable:
                log.info("%s", self._progress(row))

    def _progress(self, row: dict) -> str:
        done, elapsed = len(self.lines), time.time() - self.started
        of = f"/{self.total}" if self.total else ""
        eta = ""
        if self.total and done < self.total:
            eta = f", about {elapsed / done * (self.total - done) / 60:.1f} min left"
        return f"{done}{of} jobs done ({row['job']}: {row['status']}), {elapsed / 60:.1f} min{eta}"

    def run(self) -> None:
        while not self.stopped.wait(1.0):
            self._read()
        self._read()

    def stop(self) -> list[dict]:
        self.stopped.set()
        self.join()
        self.bar.close()
        return self.lines


class SweepReport(Callback):
    """The Hydra callback of the module docstring."""

    def __init__(self, progress: bool | None = None):
        self.progress = progress
        self._follower: _Follower | None = None
        self._job_started = 0.0

    def __getstate__(self) -> dict:
        # launchers send the callbacks to their jobs: the follower stays where the sweep runs
        return {**self.__dict__, "_follower": None}

    # -- where the sweep runs ---------------------------------------------------------------
    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        folder = Path(config.hydra.sweep.dir)
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / PROGRESS
        offset = path.stat().st_size if path.exists() else 0
        total = int(os.environ.get("MCEXP_SWEEP_JOBS", 0)) or None
        bar = self.progress if self.progress is not None else sys.stderr.isatty()
        self._follower = _Follower(path, total, offset, bar)
        self._follower.start()

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        if self._follower is None:
            return
        lines = self._follower.stop()
        folder = Path(config.hydra.sweep.dir)
        table = summary_table(lines)
        if table.empty:
            return
        table = table.sort_values("job", kind="stable").reset_index(drop=True)
        write_csv(folder / SUMMARY, table)
        elapsed = (time.time() - self._follower.started) / 60
        print(
            f"\n{len(table)} jobs in {elapsed:.1f} min; {folder / SUMMARY}:\n"
            + table.to_string(index=False, float_format=lambda v: f"{v:.4g}")
            + "\n\nthe report: "
            + shlex.join(["mcexp", "report", str(folder), "--out", f"{folder}/report"]),
            flush=True,
        )

    # -- in each job --------------------------------------------------------------------
    def on_job_start(self, config: DictConfig, **kwargs: Any) -> None:
        hc = HydraConfig.get()
        name = job_name(list(hc.overrides.task), _sweep_keys())
        fmt = logging.Formatter(f"[%(asctime)s][{name}][%(levelname)s] %(name)s: %(message)s")
        for handler in logging.getLogger().handlers:
            handler.setFormatter(fmt)
        self._name, self._job_started = name, time.time()
        logging.getLogger("mcexp").setLevel(logging.INFO)
        log.info("start: %s", hc.runtime.output_dir)

    def on_job_end(self, config: DictConfig, job_return: Any, **kwargs: Any) -> None:
        hc = HydraConfig.get()
        folder = Path(hc.runtime.output_dir)
        wall = time.time() - self._job_started
        status = "failed"
        try:
            m = read_metrics(folder)
            fresh = (m.run.finished_at or 0) >= self._job_started
            status = "done" if fresh else "skipped (complete)"
            log.info(
                "end (%s): %d/%d successes, best cost %s, %d updates, %.0f s",
                status,
                m.evaluation.success,
                m.evaluation.trials,
                "none" if m.training.best_cost is None else f"{m.training.best_cost:.5g}",
                m.training.updates,
                wall,
            )
        except (CheckpointError, ResultError, TypeError):
            log.error("end: failed after %.0f s (%s)", wall, getattr(job_return, "status", "?"))
        if hc.mode.name != "MULTIRUN":
            return
        line = json.dumps(
            {"job": self._name, "folder": str(folder), "status": status, "wall_s": wall}
        )
        with open(Path(hc.sweep.dir) / PROGRESS, "a") as f:  # one short write: atomic append
            f.write(line + "\n")

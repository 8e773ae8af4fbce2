"""Success maps: a trained policy over a regular grid of hole offsets (δx, δθ).

``mcexp maps JOB_DIR_OR_SWEEP... --out results/maps [--grid 9] [--span 3]``
re-simulates each job's policy (``policy.npz``, in the scene of its ``config.yaml``) on an
``n × n`` grid of bore-entrance poses covering ±span standard deviations of the entrance's
sideways offset (which the uncertainty's frame sets, :func:`~mcexp.core.uncertainty.
entrance_lateral_std`) and of θ (y at the estimate), and writes one CSV per job.
Re-simulating the stored policies, rather than training again in another sweep, keeps the
map of exactly the policy that Table I counted.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd

from mcexp.analysis.refusal import refuse_missing
from mcexp.core.uncertainty import PoseUncertainty, entrance_lateral_std
from mcexp.experiment import checkpoint
from mcexp.experiment.config import pose_uncertainty, scene_params
from mcexp.experiment.jobfolder import check_out, find_jobs, read_config, write_csv
from mcexp.experiment.replay import simulate_job

__all__ = ["GRID", "grid_poses", "success_grid"]

GRID = 9
"""Points per axis of a success map (the ``maps`` stage and the book)."""


def grid_poses(sigma_x: float, sigma_theta: float, n: int, span: float) -> np.ndarray:
    """Entrance offsets ``(n·n, 3)`` on a grid over ±span·σ in x (m) and θ (rad), y = 0."""
    dx = np.linspace(-span * sigma_x, span * sigma_x, n)
    dth = np.linspace(-span * sigma_theta, span * sigma_theta, n)
    gx, gth = np.meshgrid(dx, dth, indexing="ij")
    return np.column_stack([gx.ravel(), np.zeros(gx.size), gth.ravel()])


def success_grid(job: str | Path, n: int = 9, span: float = 3.0) -> pd.DataFrame:
    """Success of the job's policy at every grid offset: columns dx_mm, dtheta_deg, success,
    reason."""
    cfg = read_config(job)
    unc = pose_uncertainty(cfg)
    if not (unc.sigma_xy > 0 and unc.sigma_theta_deg > 0):
        # a job trained without uncertainty: map over the paper's camera error
        unc = PoseUncertainty(frame=unc.frame, pivot_depth=unc.pivot_depth)
    sigma_x = entrance_lateral_std(unc, scene_params(cfg))
    offsets = grid_poses(sigma_x, unc.sigma[2], n, span)
    _, _, outcome = simulate_job(job, offsets)  # offsets from the estimate, the origin
    return pd.DataFrame(
        {
            "dx_mm": offsets[:, 0] * 1e3,
            "dtheta_deg": np.rad2deg(offsets[:, 2]),
            "success": outcome.success,
            "reason": outcome.reason,
        }
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="mcexp maps", description=__doc__.split("\n")[0])
    parser.add_argument("paths", nargs="+", help="job folders or sweep folders")
    parser.add_argument("--out", default="results/maps", help="folder for the CSV files")
    parser.add_argument("--grid", type=int, default=GRID, help="points per axis")
    parser.add_argument("--span", type=float, default=3.0, help="half width in sigmas")
    args = parser.parse_args(argv)
    check_out("mcexp maps", args.out)
    refuse_missing("mcexp maps", args.paths, "a sweep or job folder")
    if args.grid < 2 or args.span <= 0:
        parser.error("--grid must be >= 2 and --span > 0")
    jobs = find_jobs(args.paths)
    if not jobs:
        parser.error(f"no finished job folders under {', '.join(args.paths)}")
    out = Path(args.out)
    started = time.perf_counter()
    for job in jobs:
        grid = success_grid(job, args.grid, args.span)
        name = f"{job.parent.name}__{job.name}.csv"
        write_csv(out / name, grid)
        print(f"{name}: {int(grid['success'].sum())}/{len(grid)} grid points succeed")
    timing = {"stage": "maps", "jobs": len(jobs), "wall_s": time.perf_counter() - started}
    checkpoint.save_json(out / "timing.json", timing)  # the report's times table reads it


if __name__ == "__main__":
    main()

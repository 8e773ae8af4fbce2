"""``mcexp fidelity [SWEEP...]``: how the physics timestep changes outcomes.

A fixed set of policies (the finished jobs under the given sweeps, e.g. the Table I policies,
plus random DMPs on ``pih``) runs on the same paired test trials at a reference step of 0.5 ms
and at each candidate step (1, 2, 2.5, 3⅓ and 5 ms: steps that divide the policy's 10 ms; 3
and 4 ms do not), with the contact time constant ``max(4 ms, 1.6 × step)``: the calibrated
4 ms wherever :data:`~mcexp.core.params.MIN_TIMECONST_STEPS` allows it, so that soft contacts
stay stable.  Per step it reports, against the reference on the same policy and trial:

- ``agreement``: the fraction of trials whose success (and failure reason) is the same;
- ``pose_error_mm``, ``angle_error_deg``: the mean distance of the final object pose;
- ``force_error_N``: the mean absolute difference of the pad normal forces, compared on the
  policy's 10 ms grid;
- ``cost_error``: the median relative difference of the trial's cost;
- ``steps_per_s`` and ``s_per_rollout``: MuJoCo's speed and a 2 s rollout's time.

The largest step whose agreement is at least that of 2 ms (the step every result was made
with before this study, :data:`BASELINE`) is the one a faster default may take: the default,
2.5 ms, was chosen so.  ``fidelity.csv`` holds every row.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd

from mcexp.analysis.refusal import refuse, refuse_missing
from mcexp.core.dmp import DMP
from mcexp.core.params import MIN_TIMECONST_STEPS, TASKS, SceneParams
from mcexp.core.uncertainty import PoseUncertainty
from mcexp.experiment.evaluate import evaluate_trials, trial_poses
from mcexp.experiment.job import exploration
from mcexp.experiment.jobfolder import check_out, find_jobs, write_csv
from mcexp.experiment.objective import Objective
from mcexp.experiment.replay import load_job
from mcexp.sim.rollout import Simulator
from mcexp.sim.scene import build_scene

__all__ = ["REFERENCE", "STEPS", "compare", "main", "policies"]

REFERENCE = 0.0005
"""The reference step (s)."""
STEPS = (0.001, 0.002, 0.0025, 0.01 / 3, 0.005)
"""The candidate steps (s): those that divide the policy's 10 ms."""
BASELINE = 0.002
"""The step the candidates are judged against: the default before this study."""

PROG = "mcexp fidelity"


def contact_timeconst(step: float) -> float:
    """The contact time constant for a step: the calibrated 4 ms, or the least stable one."""
    return max(0.004, MIN_TIMECONST_STEPS * step)


def policies(paths, n_random: int = 6, seed: int = 0) -> list[dict]:
    """The policies to compare: every finished job under ``paths`` (its scene parameters,
    DMP and weights), and ``n_random`` random DMPs on ``pih`` (5 mm of control per weight's
    standard deviation, the training's exploration)."""
    out = []
    for job in find_jobs(paths):
        _, scene, dmp, theta, _, _ = load_job(job)
        out.append(
            {
                "name": f"{job.parent.name}/{job.name}",
                "params": scene.params,
                "dmp": dmp,
                "theta": np.asarray(theta),
            }
        )
    rng = np.random.default_rng(seed)
    dmp = DMP(4, 8, 2.0, 0.01)
    scale = exploration(dmp, 0.005).reshape(dmp.shape)
    for i in range(n_random):
        out.append(
            {
                "name": f"random/{i}",
                "params": TASKS["pih"],
                "dmp": dmp,
                "theta": rng.standard_normal(dmp.shape) * scale,
            }
        )
    return out


def _run(params: SceneParams, step: float, dmp, theta, poses, threads):
    p = params.with_(timestep=step, contact_timeconst=contact_timeconst(step))
    scene = build_scene(p)
    with Simulator(scene, nthread=threads) as sim:
        test = Objective(sim, dmp, poses, scene.insertion_goal().ravel())
        started = time.perf_counter()
        rows, traj = evaluate_trials(test, theta)
        wall = time.perf_counter() - started
    every = round(dmp.dt / step)
    return rows, traj, every, wall


def compare(pols: list[dict], trials: int = 20, threads: int | None = None) -> pd.DataFrame:
    """One row per (policy, step, trial): outcome and errors against the reference step."""
    unc = PoseUncertainty()
    out = []
    for pol in pols:
        poses = trial_poses([2024, 0], unc, pol["params"], trials)
        ref_rows, ref, ref_every, _ = _run(
            pol["params"], REFERENCE, pol["dmp"], pol["theta"], poses, threads
        )
        ref_force = ref.normal_force[:, ref_every - 1 :: ref_every]
        for step in (REFERENCE, *STEPS):
            rows, traj, every, wall = (
                (ref_rows, ref, ref_every, np.nan)
                if step == REFERENCE
                else _run(pol["params"], step, pol["dmp"], pol["theta"], poses, threads)
            )
            force = traj.normal_force[:, every - 1 :: every]
            n = min(force.shape[1], ref_force.shape[1])
            dz = traj.z[:, -1] - ref.z[:, -1]
            steps = traj.z.shape[0] * traj.z.shape[1]
            for i, (row, ref_row) in enumerate(zip(rows, ref_rows, strict=True)):
                out.append(
                    {
                        "policy": pol["name"],
                        "step_ms": step * 1e3,
                        "trial": i,
                        "success": row["success"],
                        "reason": row["reason"],
                        "agree": row["reason"] == ref_row["reason"],
                        "pose_error_mm": float(np.hypot(dz[i, 0], dz[i, 1]) * 1e3),
                        "angle_error_deg": float(np.rad2deg(abs(dz[i, 2]))),
                        "force_error_N": float(np.nanmean(np.abs(force[i, :n] - ref_force[i, :n]))),
                        "cost_error": abs(row["cost"] - ref_row["cost"])
                        / max(abs(ref_row["cost"]), 1e-12),
                        "steps_per_s": steps / wall if wall == wall else np.nan,
                        "s_per_rollout": wall / traj.z.shape[0] if wall == wall else np.nan,
                    }
                )
    return pd.DataFrame(out)


def summary(rows: pd.DataFrame) -> pd.DataFrame:
    """Per step: agreement with the reference, the errors, the speed."""
    g = rows.groupby("step_ms")
    return pd.DataFrame(
        {
            "agreement": g["agree"].mean(),
            "pose_error_mm": g["pose_error_mm"].mean(),
            "angle_error_deg": g["angle_error_deg"].mean(),
            "force_error_N": g["force_error_N"].mean(),
            "cost_error": g["cost_error"].median(),
            "steps_per_s": g["steps_per_s"].mean(),
            "s_per_rollout": g["s_per_rollout"].mean(),
            "trials": g.size(),
        }
    ).reset_index()


def choose(table: pd.DataFrame) -> float:
    """The largest step (ms) whose agreement with the reference is at least the baseline's."""
    baseline = float(table.loc[np.isclose(table["step_ms"], BASELINE * 1e3), "agreement"].iloc[0])
    ok = table[(table["step_ms"] > REFERENCE * 1e3) & (table["agreement"] >= baseline)]
    return float(ok["step_ms"].max())


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n")[0])
    parser.add_argument("paths", nargs="*", help="sweep folders whose policies to compare")
    parser.add_argument("--random", type=int, default=6, help="random DMPs on pih")
    parser.add_argument("--trials", type=int, default=20, help="paired trials per policy")
    parser.add_argument("--out", default=None, help="write fidelity.csv and summary.csv here")
    args = parser.parse_args(argv)
    check_out(PROG, args.out)
    refuse_missing(PROG, args.paths)
    if args.trials < 1 or args.random < 0:
        refuse(PROG, f"--trials {args.trials} --random {args.random}: --trials >= 1, --random >= 0")
    pols = policies(args.paths, args.random)
    if not pols:
        refuse(PROG, "no policies (no jobs, --random 0)")
    rows = compare(pols, args.trials)
    table = summary(rows)
    print(f"{len(pols)} policies x {args.trials} trials, reference {REFERENCE * 1e3:g} ms")
    print(table.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    print(f"largest step at least as faithful as {BASELINE * 1e3:g} ms: {choose(table):g} ms")
    if args.out:
        write_csv(Path(args.out) / "fidelity.csv", rows)
        write_csv(Path(args.out) / "summary.csv", table)


if __name__ == "__main__":
    main()

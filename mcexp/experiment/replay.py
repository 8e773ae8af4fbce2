"""``mcexp replay JOB_DIR``: re-simulate a job's trials, render a video.

It rebuilds the scene from the job's config, the controls from its policy alone, the hole
poses from its test trials (:mod:`mcexp.experiment.jobfolder` reads them), checks that every
trial ends as recorded, and writes ``replay_trial<i>.mp4`` (or the ``--out`` path) of the chosen
trial.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from mcexp.experiment.config import criteria, scene_params
from mcexp.experiment.jobfolder import (
    hole_offsets,
    load_policy,
    missing_results,
    read_config,
    read_trials,
    refusing_damage,
)
from mcexp.experiment.objective import Objective
from mcexp.sim.render import VIDEO_SUFFIXES, render_frames, save_video
from mcexp.sim.rollout import Simulator
from mcexp.sim.scene import Scene, build_scene
from mcexp.sim.success import judge

__all__ = ["load_job", "render_trial", "replay", "simulate_job"]


def render_trial(
    scene: Scene,
    objective: Objective,
    theta: np.ndarray,
    trial: int,
    path: str | Path,
    *,
    fps: float = 25.0,
) -> Path:
    """Render trial ``trial`` of ``objective``'s poses under policy ``theta`` to ``path``."""
    controls = objective.controls(np.asarray(theta)[None])
    traj = objective.sim.rollout(controls, objective.poses[trial])
    stride = max(1, round(1.0 / (fps * scene.params.timestep)))
    return save_video(path, render_frames(scene, traj, stride=stride), fps=fps)


def load_job(job_dir: str | Path):
    """``(cfg, scene, dmp, theta, u0, goal)`` of a finished job folder; ``scene`` is the world
    the job was tested in (its ``eval.mu``, when set, replaces the pad friction)."""
    job_dir = Path(job_dir)
    cfg = read_config(job_dir)
    params = scene_params(cfg)
    if cfg.eval.mu is not None:
        params = params.with_(mu=cfg.eval.mu)
    dmp, theta, u0, goal = load_policy(job_dir)
    return cfg, build_scene(params), dmp, theta, u0, goal


def simulate_job(job_dir: str | Path, poses: np.ndarray):
    """The job's policy on hole poses ``(B, 3)`` in its test world:
    ``(scene, trajectories, outcome)``."""
    cfg, scene, dmp, theta, u0, goal = load_job(job_dir)
    poses = np.atleast_2d(poses)
    with Simulator(scene) as sim:
        if not np.allclose(sim.u0.ravel(), u0, atol=1e-12):
            raise RuntimeError(
                "the settled start differs from the recorded one: the scene or "
                "MuJoCo version changed since the job ran"
            )
        objective = Objective(sim, dmp, poses, goal)
        traj = sim.rollout(objective.controls(theta[None]).repeat(len(poses), axis=0), poses)
    return scene, traj, judge(traj, scene.params, criteria(cfg))


def replay(
    job_dir: str | Path, trial: int = 0, out: str | Path | None = None, video: bool = True
) -> dict:
    """Re-simulate the job in ``job_dir`` on its trials; returns agreement counts and the
    video path."""
    job_dir = Path(job_dir)
    trials = read_trials(job_dir)
    if not 0 <= trial < len(trials):
        raise ValueError(f"trial must be in [0, {len(trials)}), got {trial}")
    scene, traj, outcome = simulate_job(job_dir, hole_offsets(trials))  # the estimate is the origin
    path = None
    if video:
        fps = 25.0
        stride = max(1, round(1.0 / (fps * scene.params.timestep)))
        path = save_video(
            out or job_dir / f"replay_trial{trial}.mp4",
            render_frames(scene, traj, trial, stride=stride),
            fps=fps,
        )
    agree = outcome.reason == trials["reason"].to_numpy()
    return {
        "trials": len(trials),
        "agree": int(agree.sum()),
        "success": int(outcome.success.sum()),
        "video": None if path is None else str(path),
    }


@refusing_damage("mcexp replay")
def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="mcexp replay", description=__doc__.split("\n")[0])
    parser.add_argument("job_dir", help="a job folder written by python -m mcexp")
    parser.add_argument("--trial", type=int, default=0, help="which trial to render")
    parser.add_argument("--out", default=None, help="video path (.mp4 or .gif)")
    parser.add_argument("--no-video", action="store_true", help="only re-simulate and compare")
    args = parser.parse_args(argv)
    job = Path(args.job_dir)
    missing = missing_results(job)

    def refuse(what: str) -> None:
        print(f"mcexp replay: error: {what}", file=sys.stderr)
        sys.exit(2)

    if missing:
        refuse(f"{job} is not a finished job folder (missing {', '.join(missing)})")
    trials = len(read_trials(job))
    if not 0 <= args.trial < trials:
        refuse(f"--trial {args.trial}: the job has trials 0 to {trials - 1}")
    if args.out is not None and Path(args.out).suffix.lower() not in VIDEO_SUFFIXES:
        refuse(f"--out {args.out}: a video path ending in {' or '.join(VIDEO_SUFFIXES)}")
    result = replay(job, args.trial, args.out, video=not args.no_video)
    print(
        f"{result['agree']}/{result['trials']} trials end as recorded; "
        f"{result['success']} successes"
        + (f"; video: {result['video']}" if result["video"] else "")
    )
    sys.exit(0 if result["agree"] == result["trials"] else 1)


if __name__ == "__main__":
    main()

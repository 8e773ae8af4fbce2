"""``mcexp probe [KEY=VALUE ...]``: a straight insertion per Table I row.

A calibration aid: the Θ = 0 DMP (straight down from the start grasp to a full insertion at the
estimated pose, no training) on the paired test poses of every Table I row, with scene
parameters overridden from the command line (any :class:`~mcexp.sim.scene.SceneParams` field,
e.g. ``kc=4000 damping=40 clearance=0.0005``).  It prints successes per row and failure reasons,
so a calibration's effect on what a base policy faces shows in seconds.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from mcexp.core.dmp import DMP
from mcexp.core.paper import TABLE1_ROWS
from mcexp.core.uncertainty import PoseUncertainty
from mcexp.experiment.evaluate import evaluate_policy, trial_poses
from mcexp.experiment.objective import Objective
from mcexp.sim.rollout import Simulator
from mcexp.sim.scene import SceneParams, build_scene

__all__ = ["ROWS", "straight_dmp", "straight_insertion", "straight_trials"]

ROWS = TABLE1_ROWS


def straight_dmp() -> DMP:
    """The straight insertion's DMP, 2 s at 10 ms, run at Θ = 0: straight from the grasp's
    controls to the goal (its basis functions carry no weight, so their number is moot)."""
    return DMP(4, 2, 2.0, 0.01)


def straight_insertion(
    task: str,
    ratio: float,
    *,
    trials: int = 20,
    seed: int | list[int] = 2024,
    uncertainty: PoseUncertainty | None = None,
    **overrides,
) -> list[dict]:
    """Trial rows (see :func:`~mcexp.experiment.evaluate.evaluate_policy`) of the straight insertion
    under ``uncertainty`` (default: the paper's camera on the target pose); ``seed``: an int
    or a list of ints, the entropy of the test poses' generator."""
    scene = build_scene(task, chamfer_ratio=ratio, **overrides)
    poses = trial_poses(seed, uncertainty or PoseUncertainty(), scene.params, trials)
    with Simulator(scene) as sim:
        return straight_trials(sim, poses)


def straight_trials(sim: Simulator, poses: np.ndarray) -> list[dict]:
    """Trial rows of the straight insertion (the Θ = 0 DMP toward the estimate) on the hole
    poses ``(n, 3)`` in ``sim``'s scene: the part of :func:`straight_insertion` that a grid of
    cells reuses with one scene and one simulator."""
    scene = sim.scene
    dmp = straight_dmp()
    goal = scene.insertion_goal().ravel()
    return evaluate_policy(Objective(sim, dmp, poses, goal), np.zeros(dmp.shape))


def _value(text: str):
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return {"true": True, "false": False, "none": None}.get(text.lower(), text)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="mcexp probe", description=__doc__.split("\n")[0])
    parser.add_argument("overrides", nargs="*", help="SceneParams fields, KEY=VALUE")
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--seed", type=int, default=2024)
    camera = PoseUncertainty()
    parser.add_argument(
        "--sigma-xy", type=float, default=camera.sigma_xy, help="m (the paper's 0.34 mm)"
    )
    parser.add_argument(
        "--sigma-theta-deg", type=float, default=camera.sigma_theta_deg, help="the paper's 3.63"
    )
    parser.add_argument(
        "--frame", default=camera.frame, help="where the error acts: target, entrance, fixture"
    )
    parser.add_argument(
        "--pivot-depth", type=float, default=camera.pivot_depth, help="m below the entrance"
    )
    args = parser.parse_args(argv)
    try:
        uncertainty = PoseUncertainty(
            args.sigma_xy, args.sigma_theta_deg, args.frame, args.pivot_depth
        )
    except ValueError as err:
        parser.error(str(err))
    fields = {f.name for f in dataclasses.fields(SceneParams)}
    overrides = {}
    for item in args.overrides:
        key, sep, value = item.partition("=")
        if not sep or key not in fields:
            parser.error(f"{item!r}: expected KEY=VALUE with KEY one of {sorted(fields)}")
        overrides[key] = _value(value)
    for task, ratio in ROWS:
        rows = straight_insertion(
            task,
            ratio,
            trials=args.trials,
            seed=args.seed,
            uncertainty=uncertainty,
            **overrides,
        )
        reasons: dict[str, int] = {}
        for r in rows:
            reasons[r["reason"]] = reasons.get(r["reason"], 0) + 1
        ok = sum(r["success"] for r in rows)
        print(f"{task} {ratio:g}: {ok}/{len(rows)}  {reasons}")


if __name__ == "__main__":
    main()

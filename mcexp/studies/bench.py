"""``mcexp bench``: where a training update's time goes, side by side.

On the default ``pih`` scene and horizon it times, in one process:

(a) raw ``mujoco.rollout`` of the same models and controls, one thread per core;
(b) the project's whole batch evaluation, :meth:`mcexp.experiment.objective.Objective.evaluate`:
    DMP → controls → rollouts → recorded quantities → costs;
(c) a sequential reference: one rollout at a time, ``mj_step`` in a Python loop;

and prints steps/s for each, the ratios b/a and b/c, and how (b) scales with R × S.  Then:

- one training update (:func:`mcexp.experiment.train.train`: R = 15 samples and the mean on
  S = 20 scenarios, 5 mm exploration) at the default physics step and at the 2 ms step used
  before the timestep study, side by side, and their ratio;
- how much of that update's simulation comes after its rollouts were decided (diverged, or
  the grasp lost: what stopping decided rollouts early could save at most);
- (d) evaluating a policy on 20 test trials in the proxy world (``conf/world/proxy.yaml``:
  per-trial physics, latency, noise, a camera bias) against (e) the same in ``sim``, each round
  on fresh trials so neither reuses models or settled starts, and d/e;
- with ``--ppo``: instead, PPO's training against the robust DMP's, per physics step
  (:mod:`mcexp.studies.bench_rl`);
- with ``--kernels``: instead, one robust PI-BB update with the pinned kernels
  (:func:`mcexp.kernels`) against the same with the processor's own
  (``MCEXP_NATIVE_KERNELS=1``), in two worker processes timed in interleaved rounds
  (:func:`kernels_against_native`; with ``--quick``, S = 4);
- with ``--convergence`` (a :mod:`mcexp.studies.convergence` table), the rollouts each
  stopping rule spends on the Table I rows and the Table I time it implies on the machine it
  runs on: those rollouts at the measured update's seconds per rollout, and Table I's time at
  the default budget and step over its time at the earlier ones (``full`` at 2 ms), both at
  this run's rates (:func:`table1_against_before`).

The last line is one JSON object.  Each time is the best of ``--repeat`` interleaved runs,
the usual way to time on a shared machine; each ratio is given from those best times and as
the median of the ratios within a round (:func:`paired_ratio`), which a load that lasts
longer than a round cannot tilt.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import mujoco
import numpy as np
import pandas as pd

from mcexp.analysis.refusal import refuse
from mcexp.core.dmp import DMP
from mcexp.core.optim import PIBB
from mcexp.core.uncertainty import PoseUncertainty, sample_hole_poses
from mcexp.core.world import WorldRanges, apply_bias, sample_bias, sample_physics
from mcexp.experiment.evaluate import evaluate_policy
from mcexp.experiment.job import exploration
from mcexp.experiment.objective import Objective
from mcexp.experiment.train import TrainState, train
from mcexp.sim.rollout import MAX_SPEED, Simulator
from mcexp.sim.scene import build_scene
from mcexp.sim.success import SuccessCriteria
from mcexp.studies.timing import _best, _rounds, paired_ratio

_FULL = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)


def _sequential(sim: Simulator, controls: np.ndarray, poses: np.ndarray) -> None:
    """One rollout at a time with ``mj_step`` in Python, as a dmpbbo-style runner does."""
    for u, pose in zip(controls, poses, strict=True):
        m = sim._model_for(pose)
        d = mujoco.MjData(m)
        mujoco.mj_setState(m, d, sim.initial_state, _FULL)
        for ctrl in u:
            d.ctrl[:] = ctrl
            mujoco.mj_step(m, d)


def _proxy_against_sim(sim, dmp, goal, rng, *, repeat: int, trials: int = 20):
    """Best times of evaluating one policy on ``trials`` fresh trials in the proxy and in sim."""
    from mcexp.studies.transfer import proxy_ranges

    ranges = WorldRanges(**proxy_ranges())
    unc, params = PoseUncertainty(), sim.scene.params
    theta = rng.normal(scale=0.002, size=dmp.shape)

    def in_sim():
        poses = sample_hole_poses(rng, unc, params, trials)
        evaluate_policy(Objective(sim, dmp, poses, goal), theta)

    def in_proxy():
        poses = sample_hole_poses(rng, unc, params, trials)
        poses = apply_bias(poses, sample_bias(rng, ranges), unc.lever(params))
        physics = sample_physics(rng, ranges, trials, params.timestep)
        evaluate_policy(Objective(sim, dmp, poses, goal, physics=physics), theta)

    return tuple(_best(in_proxy, in_sim, repeat=max(3, repeat)))


BASELINE_STEP = 0.002
"""The physics step (s) before the timestep study, timed beside the default."""


def _one_update(sim: Simulator, dmp: DMP, poses: np.ndarray, goal: np.ndarray, seed: int = 0):
    """A function that runs one more update of a PI-BB training (the real loop) each call."""
    objective = Objective(sim, dmp, poses, goal)
    state = TrainState(
        PIBB(np.zeros(dmp.n_weights), exploration(dmp, 0.005), popsize=15),
        np.random.default_rng(seed),
    )

    def update():
        train(objective, state, updates=state.updates_done + 1, progress=False)

    return update, objective


def _update_worker(nthread: int, scenarios: int = 20) -> None:
    """A worker of :func:`kernels_against_native`: one line on stdin, one timed PI-BB update
    of a training that goes on (R = 15 and ``scenarios`` S), its seconds on stdout."""
    import time

    import mcexp

    scene = build_scene("pih")
    rng = np.random.default_rng(0)
    with Simulator(scene, nthread=nthread) as sim:
        dmp = DMP(4, 10, 2.0, 0.01)
        poses = sample_hole_poses(rng, PoseUncertainty(), scene.params, scenarios)
        update, _ = _one_update(sim, dmp, poses, scene.insertion_goal().ravel())
        update()  # warm: the models and the settled start are built once
        print(json.dumps(mcexp.kernels()), flush=True)
        for _ in sys.stdin:
            start = time.perf_counter()
            update()
            print(time.perf_counter() - start, flush=True)


def kernels_against_native(
    *, repeat: int = 3, threads: int | None = None, quick: bool = False
) -> dict:
    """One robust PI-BB update with the pinned kernels (``a``) against the processor's own
    (``b``), each in a worker process of its own (the kernels are chosen when NumPy loads),
    timed in ``repeat`` interleaved rounds; prints and returns the best times and a/b.
    ``quick``: S = 4 scenarios instead of 20, a fifth of the work."""
    import subprocess

    nthread = threads or os.cpu_count() or 1
    scenarios = 4 if quick else 20
    code = f"from mcexp.studies.bench import _update_worker; _update_worker({nthread}, {scenarios})"
    pinned_env = {k: v for k, v in os.environ.items() if k != "MCEXP_NATIVE_KERNELS"}
    pinning = ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES")
    native_env = {k: v for k, v in os.environ.items() if k not in pinning}
    native_env["MCEXP_NATIVE_KERNELS"] = "1"
    workers = [
        subprocess.Popen(
            [sys.executable, "-c", code],
            env=env,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        for env in (pinned_env, native_env)
    ]
    try:
        states = [json.loads(w.stdout.readline()) for w in workers]
        times = np.empty((repeat, 2))
        for k in range(repeat):
            for i, w in enumerate(workers):
                w.stdin.write("\n")
                w.stdin.flush()
                times[k, i] = float(w.stdout.readline())
    finally:
        for w in workers:
            w.stdin.close()
            w.wait(timeout=60)
    a, b = times.min(axis=0)
    result = {
        "pinned": states[0],
        "native": states[1],
        "pinned_update_s": float(a),
        "native_update_s": float(b),
        "pinned_over_native": float(a / b),
        "pinned_over_native_paired": paired_ratio(times, 0, 1),
        "repeat": repeat,
        "threads": nthread,
        "scenarios": scenarios,
    }
    print(
        f"one robust PI-BB update (R = 15, S = {scenarios}, {nthread} threads), best of {repeat}:"
    )
    print(f"  (a) pinned kernels ({states[0]['why']}): {a:.3f} s")
    print(f"  (b) the processor's own ({states[1]['why']}): {b:.3f} s")
    print(f"  a/b = {a / b:.3f} (paired per round {result['pinned_over_native_paired']:.3f})")
    print(json.dumps(result))
    return result


def decided_after(sim: Simulator, traj) -> float:
    """The fraction of a batch's simulated steps that came after each rollout was decided:
    it diverged (a watched speed above ``MAX_SPEED``, or NaN) or lost its grasp (a pad more
    than the success criteria's ``hold_tol`` off its contact point)."""
    lay = sim._layout
    speed = np.abs(traj.state[..., lay.qvel][..., lay.watched]).max(axis=-1)
    with np.errstate(invalid="ignore"):
        decided = ~(speed <= MAX_SPEED) | ~(traj.slip.max(axis=-1) <= SuccessCriteria().hold_tol)
    n = decided.shape[1]
    first = np.where(decided.any(axis=1), decided.argmax(axis=1) + 1, n)
    return float((n - first).sum() / decided.size)


def table1_estimate(convergence: pd.DataFrame, s_per_rollout: float) -> pd.DataFrame:
    """Per stopping rule: the Table I rows' rollouts (study ``table1``, pih and mmpih, base and
    robust, every seed) and the minutes they take at ``s_per_rollout``."""
    rows = convergence[
        (convergence["study"] == "table1") & convergence["task"].isin(["pih", "mmpih"])
    ]
    out = rows.groupby("rule", sort=False).agg(jobs=("job", "size"), rollouts=("rollouts", "sum"))
    out["minutes"] = out["rollouts"] * s_per_rollout / 60
    return out.reset_index()


def table1_against_before(
    table: pd.DataFrame, s_per_rollout: float, s_per_rollout_before: float
) -> float:
    """Table I's time at the defaults over its time at the settings before the speed work,
    both from one run's measured rates: the default rule's (``fast``) rollouts at the default
    step against ``full``'s rollouts at the 2 ms step (:data:`BASELINE_STEP`).  It does not depend
    on how fast the machine happens to be, so it compares across machines and runs.  A table
    from before the ``full`` rule was named so calls it ``default``; NaN if a rule is missing."""
    rollouts = table.set_index("rule")["rollouts"]
    full = "full" if "full" in rollouts else "default"  # tables made before the rename
    if "fast" not in rollouts or full not in rollouts:
        return float("nan")
    return float(rollouts["fast"] * s_per_rollout / (rollouts[full] * s_per_rollout_before))


R_MAIN = 15
"""Samples per update, R, in every batch the bench times."""


def _throughput(sim, dmp, goal, poses, rng, *, quick: bool, repeat: int, nthread: int) -> dict:
    """(a) raw ``mujoco.rollout``, (b) the project's batch evaluation and (c) the sequential
    reference on the same R × S controls (S = 4 scenarios with ``quick``, else 20): steps/s
    from the best times, and the ratios b/a and b/c paired per round."""
    s_main = 4 if quick else 20  # R x S = 60 or 300 rollouts
    obj = Objective(sim, dmp, poses[:s_main], goal)
    theta = rng.normal(scale=0.002, size=(R_MAIN, 4, 10))
    controls = np.repeat(obj.controls(theta), s_main, axis=0)
    batch_poses = np.tile(obj.poses, (R_MAIN, 1))
    models = [sim._model_for(p) for p in batch_poses]
    steps = controls.shape[0] * controls.shape[1]
    pool = mujoco.rollout.Rollout(nthread=nthread if nthread > 1 else 0)
    data = [mujoco.MjData(sim.scene.model) for _ in range(nthread)]

    def raw():
        pool.rollout(
            models,
            data,
            sim.initial_state[None],
            controls,
            initial_warmstart=sim.initial_warmstart[None],
        )

    n_seq = 4 if quick else 10
    times = _rounds(
        raw,
        lambda: obj.evaluate(theta),
        lambda: _sequential(sim, controls[:n_seq], batch_poses[:n_seq]),
        repeat=repeat,
    )
    raw_s, project_s, seq_s = times.min(axis=0)
    pool.close()
    return {
        "rollouts": controls.shape[0],
        "steps": controls.shape[1],
        "raw_steps_per_s": steps / raw_s,
        "project_steps_per_s": steps / project_s,
        "sequential_steps_per_s": n_seq * controls.shape[1] / seq_s,
        # per round, in steps/s: b/a = t_a / t_b; b/c = (t_c / n_seq) / (t_b / batch)
        "b_over_a_paired": paired_ratio(times, 0, 1),
        "b_over_c_paired": paired_ratio(times, 2, 1) * controls.shape[0] / n_seq,
    }


def _growth(sim, dmp, goal, poses, rng, sizes, *, steps: int, repeat: int) -> dict[int, float]:
    """Steps/s of (b), the batch evaluation, per batch size R × S for each of ``sizes``."""
    growth = {}
    for b in sizes:
        o = Objective(sim, dmp, poses[: max(b // R_MAIN, 1)], goal)
        th = rng.normal(scale=0.002, size=(R_MAIN, 4, 10))
        (t,) = _best(lambda o=o, th=th: o.evaluate(th), repeat=max(1, repeat - 1))
        growth[R_MAIN * o.poses.shape[0]] = R_MAIN * o.poses.shape[0] * steps / t
    return growth


def _updates(sim, dmp, goal, poses, *, repeat: int, duration: float, policy_dt: float):
    """One PI-BB update on ``poses`` at the default step against one at
    :data:`BASELINE_STEP`: their best times and paired ratio, and the default step's
    objective (its training advanced by the updates timed)."""
    update, objective = _one_update(sim, dmp, poses, goal)
    old = build_scene(sim.scene.params.with_(timestep=BASELINE_STEP))
    with Simulator(old, nthread=sim.nthread) as old_sim:
        old_dmp = DMP(4, 10, duration, policy_dt)
        update_old, _ = _one_update(old_sim, old_dmp, poses, goal)
        update_times = _rounds(update, update_old, repeat=max(1, repeat - 1))
    update_s, update_old_s = update_times.min(axis=0)
    timed = {
        "update_s": update_s,
        "update_baseline_s": update_old_s,
        "update_ratio": update_s / update_old_s,
        "update_ratio_paired": paired_ratio(update_times, 0, 1),
    }
    return timed, objective


def _print_rates(result: dict, growth: dict[int, float]) -> None:
    """The human-readable lines of (a)–(e), the growth and the update times."""
    rollouts, steps, rate = result["rollouts"], result["steps"], result["project_steps_per_s"]
    step_ms, repeat = result["timestep"] * 1e3, result["repeat"]
    print(
        f"scene pih, {steps} steps of {step_ms:g} ms, "
        f"policy dt {result['policy_dt'] * 1e3:g} ms, {result['threads']} thread(s)"
    )
    print(
        f"(a) raw mujoco.rollout, {rollouts} rollouts: {result['raw_steps_per_s']:12,.0f} steps/s"
    )
    print(f"(b) project batch evaluation:       {rate:12,.0f} steps/s")
    print(f"(c) sequential mj_step in Python:   {result['sequential_steps_per_s']:12,.0f} steps/s")
    print(
        f"b/a = {result['b_over_a']:.3f}   b/c = {result['b_over_c']:.2f}   (best times;"
        f" paired per round, median of {repeat}: b/a = {result['b_over_a_paired']:.3f},"
        f" b/c = {result['b_over_c_paired']:.2f})"
    )
    print(
        "growth of (b) with R x S: "
        + ", ".join(f"{k}: {v:,.0f} steps/s ({k * steps / v:.2f} s)" for k, v in growth.items())
    )
    print(
        f"one PI-BB update, R = 15, S = 20: {result['update_s']:.2f} s at {step_ms:g} ms, "
        f"{result['update_baseline_s']:.2f} s at {BASELINE_STEP * 1e3:g} ms; ratio "
        f"{result['update_ratio']:.3f} (paired per round: {result['update_ratio_paired']:.3f})"
    )
    print(f"steps simulated after their rollout was decided: {result['decided_after']:.1%}")
    print(
        f"(d) a policy on 20 trials in the proxy world: {result['proxy_eval_s']:.3f} s; "
        f"(e) in sim: {result['sim_eval_s']:.3f} s; d/e = {result['proxy_over_sim']:.3f}"
    )


def _table1_time(convergence: str, result: dict) -> tuple[list[dict], float]:
    """With a convergence table: the rollouts and minutes of Table I per stopping rule at the
    measured update's seconds per rollout, printed, and :func:`table1_against_before`."""
    s_per_rollout = result["update_s"] / (16 * 20)
    s_per_rollout_before = result["update_baseline_s"] / (16 * 20)
    table = table1_estimate(pd.read_csv(convergence), s_per_rollout)
    against_before = table1_against_before(table, s_per_rollout, s_per_rollout_before)
    print(
        f"Table I at {s_per_rollout * 1e3:.1f} ms a rollout ({result['threads']} threads), "
        "per rule:\n" + table.to_string(index=False, float_format=lambda v: f"{v:.1f}")
    )
    print(
        f"Table I at the defaults (budget fast, {result['timestep'] * 1e3:g} ms) against the "
        f"earlier ones (budget full, {BASELINE_STEP * 1e3:g} ms), at this run's rates: "
        f"{against_before:.3f}"
    )
    return table.to_dict("records"), against_before


_KEYS = (
    "raw_steps_per_s",
    "project_steps_per_s",
    "sequential_steps_per_s",
    "update_s",
    "update_baseline_s",
    "update_ratio",
    "update_ratio_paired",
    "timestep",
    "baseline_timestep",
    "decided_after",
    "s_per_rollout",
    "table1",
    "table1_against_before",
    "threads",
    "b_over_a",
    "b_over_c",
    "b_over_a_paired",
    "b_over_c_paired",
    "repeat",
    "growth_steps_per_s",
    "proxy_eval_s",
    "sim_eval_s",
    "proxy_over_sim",
    "quick",
)
"""The keys of :func:`run`'s result, in the order of its JSON line."""


def run(
    *,
    quick: bool = False,
    repeat: int = 3,
    nthread: int | None = None,
    duration: float = 2.0,
    policy_dt: float = 0.01,
    convergence: str | None = None,
) -> dict:
    """Time (a)–(e), the update and the growth (module docstring), print them and return
    them as a dict (also printed as the last line, JSON)."""
    nthread = nthread or os.cpu_count() or 1
    scene = build_scene("pih")
    rng = np.random.default_rng(0)
    sizes = (15, 30, 60) if quick else (75, 150, 300, 600)
    with Simulator(scene, nthread=nthread) as sim:
        dmp = DMP(4, 10, duration, policy_dt)
        goal = scene.insertion_goal().ravel()
        poses = sample_hole_poses(rng, PoseUncertainty(), scene.params, max(sizes))
        r = _throughput(sim, dmp, goal, poses, rng, quick=quick, repeat=repeat, nthread=nthread)
        growth = _growth(sim, dmp, goal, poses, rng, sizes, steps=r["steps"], repeat=repeat)
        timed, upd = _updates(
            sim, dmp, goal, poses[:20], repeat=repeat, duration=duration, policy_dt=policy_dt
        )
        r.update(timed)
        samples = upd.evaluate(
            rng.normal(size=(R_MAIN, 4, 10)) * exploration(dmp, 0.005).reshape(4, 10)
        )
        r["decided_after"] = decided_after(sim, samples.trajectories)
        r["proxy_eval_s"], r["sim_eval_s"] = _proxy_against_sim(sim, dmp, goal, rng, repeat=repeat)
    r.update(timestep=scene.params.timestep, baseline_timestep=BASELINE_STEP, threads=nthread)
    r.update(repeat=repeat, quick=quick, policy_dt=policy_dt)
    r["b_over_a"] = r["project_steps_per_s"] / r["raw_steps_per_s"]
    r["b_over_c"] = r["project_steps_per_s"] / r["sequential_steps_per_s"]
    r["proxy_over_sim"] = r["proxy_eval_s"] / r["sim_eval_s"]
    r["growth_steps_per_s"] = {str(k): v for k, v in growth.items()}
    _print_rates(r, growth)
    r["s_per_rollout"] = r["update_s"] / (16 * 20)
    r["table1"] = r["table1_against_before"] = None
    if convergence is not None:
        r["table1"], r["table1_against_before"] = _table1_time(convergence, r)
    result = {key: r[key] for key in _KEYS}
    print(json.dumps(result))
    return result


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="mcexp bench", description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer rollouts, under a minute")
    parser.add_argument("--repeat", type=int, default=3, help="take the best of this many runs")
    parser.add_argument("--threads", type=int, default=None, help="MuJoCo threads (cores)")
    parser.add_argument(
        "--fidelity",
        nargs="*",
        metavar="SWEEP",
        default=None,
        help="instead: the timestep fidelity study on these sweeps' policies (mcexp fidelity)",
    )
    parser.add_argument(
        "--ppo",
        nargs="*",
        metavar="OVERRIDE",
        default=None,
        help="instead: PPO's training against the robust DMP's per physics step "
        "(mcexp.studies.bench_rl; the rl extra), with optional overrides such as rl.n_envs=32",
    )
    parser.add_argument(
        "--kernels",
        action="store_true",
        help="instead: a robust update with the pinned kernels against the processor's own",
    )
    parser.add_argument(
        "--convergence",
        default=None,
        metavar="CSV",
        help="a convergence study's convergence.csv: Table I's rollouts and time per rule",
    )
    args = parser.parse_args(argv)
    if args.fidelity is not None:
        from mcexp.studies.fidelity import main as fidelity

        fidelity(args.fidelity)
        return
    if args.ppo is not None:
        from mcexp.studies.bench_rl import ppo_against_dmp

        ppo_against_dmp(repeat=args.repeat, threads=args.threads, overrides=args.ppo)
        return
    if args.kernels:
        kernels_against_native(repeat=args.repeat, threads=args.threads, quick=args.quick)
        return
    if args.convergence is not None and not Path(args.convergence).is_file():
        refuse(
            "mcexp bench",
            f"--convergence {args.convergence}: no such file (a convergence.csv of mcexp "
            "convergence)",
        )
    run(quick=args.quick, repeat=args.repeat, nthread=args.threads, convergence=args.convergence)


if __name__ == "__main__":
    main()

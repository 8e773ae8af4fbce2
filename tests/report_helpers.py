"""Hand-made job folders and proxy/gap tables for the report's tests (the files
``mcexp.experiment.job`` and ``mcexp transfer`` write), and the closed forms the
tests compare with."""

import json
import math
from pathlib import Path
from statistics import NormalDist

import numpy as np
import pandas as pd

Z = NormalDist().inv_cdf(0.975)
TRIALS = 20


def wilson_closed_form(k, n, z=Z):
    p = k / n
    centre = p + z * z / (2 * n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return (centre - half) / (1 + z * z / n), (centre + half) / (1 + z * z / n)


def mcnemar_closed_form(b, c):
    """Two-sided exact binomial test of b successes in b + c at 1/2, by direct summation."""
    n = b + c
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(min(b, c) + 1)) / 2**n
    return 1.0 if b == c else min(1.0, 2 * tail)


def outcomes(k, n=TRIALS, first=0):
    """``n`` booleans with ``k`` successes starting at trial ``first`` (cyclically)."""
    ok = np.zeros(n, dtype=bool)
    ok[(first + np.arange(k)) % n] = True
    return ok


def write_job(
    root,
    sweep,
    *,
    task="pih",
    ratio=0.385,
    method="base",
    seed=0,
    success,
    frame="target",
    study="table1",
    flat=False,
    shuffle=None,
    name=None,
    drop=(),
    dx_shift=0.0,
    mu=0.6,
    eval_mu=None,
    extra=None,
):
    """A finished job folder as ``mcexp.experiment.job`` writes it (the files the report reads)."""
    name = name or f"frame={frame},method={method},seed={seed},task.chamfer_ratio={ratio}"
    job = Path(root) / sweep / name
    job.mkdir(parents=True)
    success = np.asarray(success, dtype=bool)
    trials = pd.DataFrame(
        {
            "trial": np.arange(len(success)),
            "success": success,
            "reason": np.where(success, "inserted", "jammed"),
            "dx_mm": np.linspace(-0.5, 0.5, len(success)) + dx_shift,
            "dy_mm": 0.0,
            "dtheta_deg": np.linspace(-5, 5, len(success)),
        }
    )
    if shuffle is not None:
        trials = trials.iloc[shuffle].reset_index(drop=True)
    trials.to_csv(job / "trials.csv", index=False)
    start, end = 10.0, 9.8 if flat else 4.0
    updates = np.arange(1, 6)
    best = np.linspace(start, end, len(updates))
    curve = {
        "update": updates,
        "mean_total": best + 0.5 * (updates > 1),
        "best_sample": best,
        "best_total": best,
    }
    for comp in ("terminal", "friction", "squeeze", "stability", "regularisation"):
        curve[f"mean_{comp}"] = best / 5
    curve["sigma"] = 0.1
    pd.DataFrame(curve).to_csv(job / "curve.csv", index=False)
    (job / "config.yaml").write_text(
        "cost:\n  alpha: [1.0, 1.0, 1.0, 1.0, 1.0]\nuncertainty:\n  name: camera\n"
    )
    metrics = {
        "study": study,
        "task": task,
        "method": method,
        "chamfer_ratio": ratio,
        "mu": mu,
        "seed": seed,
        "eval_seed": 2024,
        "success": int(success.sum()),
        "trials": len(success),
        "frame": frame,
        "start_cost": start,
        "best_cost": end,
        "final_cost": {"total": end, "terminal": end / 2},
        "improvement": (start - end) / start,
        "flat_curve": flat,
        "wall_s": 60.0,
        "finished_at": 1_000_000.0 + 100 * seed,
        "reasons": {"inserted": int(success.sum())},
    }
    if eval_mu is not None:
        metrics["eval_mu"] = eval_mu
    metrics.update(extra or {})
    if frame is None:
        del metrics["frame"]
    for key in drop:
        del metrics[key]
    (job / "metrics.json").write_text(json.dumps(metrics))
    return job


# Per seed of pih 0.385: base and robust outcomes with known discordant pairs.
# seed 0: base trials 0-9 succeed, robust 0-17: b = 8, c = 0
# seed 1: base 0-11, robust 2-19 (18 successes): b = 8 (12..19), c = 2 (0, 1)
# seed 2: base 0-4, robust 0-15: b = 11, c = 0
CELL = {
    0: (outcomes(10), outcomes(18)),
    1: (outcomes(12), outcomes(18, first=2)),
    2: (outcomes(5), outcomes(16)),
}


CELL_B = sum(int((r & ~b).sum()) for b, r in CELL.values())


CELL_C = sum(int((b & ~r).sum()) for b, r in CELL.values())


def write_cell(root, sweep="pih", shuffle_seed1=None, **kw):
    for seed, (base, robust) in CELL.items():
        write_job(root, sweep, method="base", seed=seed, success=base, **kw)
        write_job(
            root,
            sweep,
            method="robust",
            seed=seed,
            success=robust,
            shuffle=shuffle_seed1 if seed == 1 else None,
            **kw,
        )


# ---------------------------------------------------------------------------------------------
# The proxy world: Table I, the friction cross-test and the gap sensitivity
# (mcexp.studies.transfer's trials_proxy.csv and gaps.csv, made here by hand).

PHYSICS = ("pad1_mu_factor", "kc1_factor", "mass_factor", "grasp_offset_mm", "latency_steps")


# Proxy outcomes per Table I row, seed and method (robust_dr only on pih 0.128).
PROXY = {
    ("pih", 0.128): {
        0: {"base": outcomes(4), "robust": outcomes(15), "robust_dr": outcomes(17)},
        1: {
            "base": outcomes(6, first=3),
            "robust": outcomes(14),
            "robust_dr": outcomes(13, first=2),
        },
        2: {"base": outcomes(2), "robust": outcomes(16, first=4), "robust_dr": outcomes(18)},
    },
    ("pih", 0.385): {
        0: {"base": outcomes(9), "robust": outcomes(19)},
        1: {"base": outcomes(8, first=12), "robust": outcomes(18)},
        2: {"base": outcomes(10), "robust": outcomes(20)},
    },
}


SIM = {  # successes in sim per row, method and seed
    ("pih", 0.128): {"base": (5, 7, 3), "robust": (17, 18, 16), "robust_dr": (18, 18, 19)},
    ("pih", 0.385): {"base": (11, 12, 10), "robust": (20, 19, 20)},
}


COST = {"robust": (100.0, 1000), "robust_dr": (300.0, 3000)}  # wall_s and rollouts per seed + 1


def write_proxy_jobs(root, with_dr=True):
    """Sim job folders of :data:`SIM` (robust_dr in its own sweep, with distinct costs)."""
    for (task, ratio), methods in SIM.items():
        for method, counts in methods.items():
            if method == "robust_dr" and not with_dr:
                continue
            for seed, k in enumerate(counts):
                extra = {}
                if method in COST:
                    wall, rollouts = COST[method]
                    extra = {
                        "wall_s": wall * (seed + 1),
                        "rollouts_simulated": rollouts * (seed + 1),
                    }
                write_job(
                    root,
                    "pih_dr" if method == "robust_dr" else task,
                    task=task,
                    ratio=ratio,
                    method=method,
                    seed=seed,
                    success=outcomes(k),
                    extra=extra,
                )


def proxy_trials(df, outcome, *, reverse=None, physics_shift=None):
    """``trials_proxy.csv`` for the jobs of ``df``: ``outcome(job)`` → the proxy successes
    (None: no proxy trials); poses and physics per seed, alike for every method of a seed.
    ``reverse``: (sweep, job) whose rows are written in reverse; ``physics_shift``: (sweep,
    job) whose physics differs."""
    frames = []
    for _, job in df.iterrows():
        ok = outcome(job)
        if ok is None:
            continue
        rng = np.random.default_rng(int(job["seed"]))
        n = len(ok)
        t = pd.DataFrame(
            {
                "sweep": job["sweep"],
                "job": job["job"],
                "study": job["study"],
                "task": job["task"],
                "chamfer_ratio": job["chamfer_ratio"],
                "method": job["method"],
                "seed": job["seed"],
                "mu": job["mu"],
                "eval_mu": job["eval_mu"],
                "frame": job["frame"],
                "trial": np.arange(n),
                "dx_mm": np.linspace(-0.5, 0.5, n) + 0.3,
                "dy_mm": 0.0,
                "dtheta_deg": np.linspace(-5, 5, n),
                "success": ok,
                "reason": np.where(ok, "success", "jammed"),
                **{c: rng.uniform(0.8, 1.2, n) for c in PHYSICS},
            }
        )
        key = (job["sweep"], job["job"])
        if physics_shift == key:
            t["kc1_factor"] += 0.05
        if reverse == key:
            t = t.iloc[::-1]
        frames.append(t)
    return pd.concat(frames, ignore_index=True)


def proxy_outcome(job):
    return PROXY[(job["task"], job["chamfer_ratio"])][int(job["seed"])].get(job["method"])


def expected_pairs(row, first, second):
    """Discordant proxy pairs pooled over seeds, second against first, by trial index."""
    seeds = PROXY[row]
    b = sum(int((s[second] & ~s[first]).sum()) for s in seeds.values())
    c = sum(int((s[first] & ~s[second]).sum()) for s in seeds.values())
    return b, c


FRICTION = {  # (trained μ, world μ) → successes in sim, in the proxy
    (0.05, 0.05): (9, 7),
    (0.05, 0.6): (12, 10),
    (0.6, 0.05): (3, 1),
    (0.6, 0.6): (15, 14),
}


def write_friction(root):
    for (mu, world), (k, _) in FRICTION.items():
        write_job(
            root,
            "friction",
            study="friction",
            method="base",
            mu=mu,
            eval_mu=world,
            success=outcomes(k),
            name=f"eval.mu={world},method=base,seed=0,task.mu={mu}",
        )


def friction_outcome(job):
    if job["study"] != "friction":
        return proxy_outcome(job)
    return outcomes(FRICTION[(job["mu"], job["eval_mu"])][1])


GAP_LEVELS = [("kc", "low", -0.2), ("kc", "high", 0.2), ("latency", "high", 0.02)] + [
    ("camera_bias_xy", "low", -5e-4),
    ("camera_bias_xy", "high", 5e-4),
]


def gap_rows(df):
    """``gaps.csv`` rows for the Table I jobs of ``df``: success = sim_success + a known
    offset per method, level and seed (clipped to [0, 20])."""
    rows = []
    for _, job in df[df["study"] == "table1"].iterrows():
        sim = int(job["success"])
        for i, (key, level, value) in enumerate(GAP_LEVELS):
            rows.append(
                {
                    "sweep": job["sweep"],
                    "job": job["job"],
                    "study": "table1",
                    "task": job["task"],
                    "chamfer_ratio": job["chamfer_ratio"],
                    "method": job["method"],
                    "seed": job["seed"],
                    "frame": job["frame"],
                    "key": key,
                    "level": level,
                    "value": value,
                    "success": int(np.clip(sim + gap_offset(job["method"], i, job["seed"]), 0, 20)),
                    "trials": TRIALS,
                    "sim_success": sim,
                }
            )
    return pd.DataFrame(rows)


def gap_offset(method, i, seed):
    return {"base": [-3, 1, -2, 0, -1], "robust": [0, 0, -4, 1, 0]}.get(method, [1] * 5)[i] - (
        seed == 2 and i == 0
    )


def expected_change(df, method, ratio, i):
    jobs = df[(df["method"] == method) & (df["chamfer_ratio"] == ratio)]
    total = 0
    for _, job in jobs.iterrows():
        sim = int(job["success"])
        total += int(np.clip(sim + gap_offset(method, i, job["seed"]), 0, 20)) - sim
    return total


LABELS = [
    "k_c −20 %",
    "k_c +20 %",
    "latency 20 ms",
    "camera bias x −0.5 mm",
    "camera bias x +0.5 mm",
]


def write_transfer(folder, df, trials_outcome=proxy_outcome):
    folder.mkdir(parents=True)
    proxy_trials(df, trials_outcome).to_csv(folder / "trials_proxy.csv", index=False)
    gap_rows(df).to_csv(folder / "gaps.csv", index=False)
    world = {"name": "proxy", "pad_mu": 0.3, "kc": 0.2, "latency": 0.02, "camera_bias_xy": 5e-4}
    (folder / "transfer.json").write_text(json.dumps({"world": world, "jobs": len(df)}))

"""A job's largest arrays, estimated from its sizes before anything is simulated, and the
memory the machine has available for them.

A training update simulates ``(R + 1) × S`` rollouts (its samples and the mean, on every
scenario) in one batch of ``n`` physics steps each (``policy.duration / policy.dt`` samples,
each held ``policy.dt / physics.timestep`` steps), and every rollout records
:data:`ROLLOUT_FLOATS` numbers per step (:class:`mcexp.sim.rollout.Trajectories`); the previous
update's trajectories are still held while the next batch is simulated, so two batches are
counted.  The test trials are one batch of ``eval.trials`` rollouts, twice (the policy and the
straight insertion, evaluated one after the other), with what the success judgement derives
from them at the physics rate (:data:`DERIVED_FLOATS`).  The policy samples are
``(R + 1) × K·P`` weights, repeated once per scenario for the cost; the video frames are the
test trials' states at :data:`~mcexp.experiment.jobfolder.FPS` frames a second (float32).

:func:`largest_arrays` counts them (the tests check the rollout count against the ``nbytes`` of
a real batch); :func:`available_memory` reads what the machine can give.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from mcexp.experiment.jobfolder import FPS

__all__ = [
    "DERIVED_FLOATS",
    "ROLLOUT_FLOATS",
    "Arrays",
    "available_memory",
    "gib",
    "largest_arrays",
    "peak_bytes",
]

ROLLOUT_FLOATS = {"state": 19, "sensordata": 12, "controls": 4}
"""Numbers a rollout records per physics step: MuJoCo's full physics state (the time, 9
``qpos`` and 9 ``qvel``: the object's three joints and each pad's two slides and hinge), the
sensor data (each pad's contact force and torque) and the four controls; the same in every
task (a test checks them against the compiled scenes)."""

DERIVED_FLOATS = 20
"""Numbers per test rollout and physics step that evaluation derives from a trajectory: the
model's contact points (4), the pads' contact forces (6), their normal and tangential
magnitudes (4), the slip and its temporaries (6)."""

_FLOAT = 8  # float64
_FRAME_FLOAT = 4  # float32 (frames.npz)


@dataclass(frozen=True)
class Arrays:
    """One estimated array group: its bytes, how they were counted, and the keys that set them."""

    name: str
    nbytes: int
    counted: str
    keys: tuple[str, ...]  # the config keys that set the count
    phase: str  # "training" or "test": the arrays of one phase are held at the same time


def largest_arrays(
    *, popsize: int, scenarios: int, trials: int, steps: int, weights: int, duration: float
) -> list[Arrays]:
    """The job's largest arrays, largest first.

    ``popsize`` R, ``scenarios`` S (1 for base), ``trials`` the test trials, ``steps`` the
    physics steps of one rollout, ``weights`` K·P, ``duration`` the policy's (s).
    """
    per_step = sum(ROLLOUT_FLOATS.values())
    batch = (popsize + 1) * scenarios
    frames = int(duration * FPS) + 1
    found = [
        Arrays(
            "training rollouts",
            2 * batch * steps * per_step * _FLOAT,
            f"2 updates x {batch} rollouts ((R + 1) x S) x {steps} steps x {per_step} numbers",
            ("optimizer.popsize", "method.scenarios", "policy.duration"),
            "training",
        ),
        Arrays(
            "test rollouts",
            2 * trials * steps * (per_step + DERIVED_FLOATS) * _FLOAT,
            f"2 x {trials} trials x {steps} steps x {per_step + DERIVED_FLOATS} numbers",
            ("eval.trials", "policy.duration"),
            "test",
        ),
        Arrays(
            "policy samples",
            (popsize + 1) * (scenarios + 2) * weights * _FLOAT,
            f"{popsize + 1} samples x (S + 2) copies x {weights} weights",
            ("optimizer.popsize", "method.scenarios", "policy.n_basis"),
            "training",
        ),
        Arrays(
            "video frames",
            trials * frames * ROLLOUT_FLOATS["state"] * _FRAME_FLOAT,
            f"{trials} trials x {frames} frames x {ROLLOUT_FLOATS['state']} float32",
            ("eval.trials", "policy.duration"),
            "test",
        ),
    ]
    return sorted(found, key=lambda a: -a.nbytes)


def peak_bytes(arrays: list[Arrays]) -> int:
    """The most bytes held at once: the larger phase (training, test) of ``arrays``."""
    phases: dict[str, int] = {}
    for a in arrays:
        phases[a.phase] = phases.get(a.phase, 0) + a.nbytes
    return max(phases.values())


def available_memory() -> int | None:
    """Bytes of memory available to this process now, or None where it cannot be read.

    ``MemAvailable`` of ``/proc/meminfo`` (free memory and what the page cache can give back),
    else the free pages (``os.sysconf``); at most what a cgroup (v2) memory limit leaves.
    """
    free = _meminfo_available()
    if free is None:
        try:
            free = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_AVPHYS_PAGES")
        except (ValueError, OSError, AttributeError):
            return None
    limit = _cgroup_left()
    return free if limit is None else min(free, limit)


def _meminfo_available() -> int | None:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _cgroup_left(root: Path = Path("/sys/fs/cgroup")) -> int | None:
    """What this process's cgroup v2 memory limit leaves, or None (no limit, or no cgroup)."""
    try:
        limit = (root / "memory.max").read_text().strip()
        if limit == "max":
            return None
        return max(0, int(limit) - int((root / "memory.current").read_text()))
    except (OSError, ValueError):
        return None


def gib(nbytes: float) -> str:
    """``nbytes`` in GiB, three significant figures."""
    return f"{nbytes / 2**30:.3g} GiB"

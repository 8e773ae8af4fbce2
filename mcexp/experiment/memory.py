"""A job's largest arrays, estimated from its sizes before anything is simulated, and the
memory the machine has available for them.

A training update simulates ``(R + 1) × S`` rollouts (its samples and the mean, on every
scenario) in one batch of ``n`` physics steps each (``policy.duration / policy.dt`` samples,
each held ``policy.dt / physics.timestep`` steps), and every rollout records
:data:`ROLLOUT_FLOATS` numbers per step (:class:`mcexp.sim.rollout.Trajectories`); the previous
update's trajectories are still held while the next batch is simulated, so two records are
counted, with :data:`TRAINING_TEMPORARIES` more per step (the controls' magnitude check, the
cost's terms).  The test trials are one batch of ``eval.trials`` rollouts, twice (the policy
and the straight insertion, evaluated one after the other), each with what the success
judgement keeps (:data:`DERIVED_FLOATS`), and :data:`TEST_TEMPORARIES` more while it judges.
The policy samples are ``(R + 1) × K·P`` weights, repeated once per scenario for the cost; the
video frames are the test trials' states at :data:`~mcexp.experiment.jobfolder.FPS` frames a
second (float32).

:func:`largest_arrays` counts them.  The tests check the records against the ``nbytes`` of a
real job's batches, and the whole count against the peak of the memory a real job's arrays
take (``tracemalloc``): the temporaries are that measurement's.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from mcexp.experiment.jobfolder import FPS

__all__ = [
    "DERIVED_FLOATS",
    "PROXY_FLOATS",
    "ROLLOUT_FLOATS",
    "TEST_TEMPORARIES",
    "TRAINING_TEMPORARIES",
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

DERIVED_FLOATS = 18
"""Numbers per test rollout and physics step that the success judgement derives from a
trajectory and keeps (cached): the model's contact points (4), the pads' pivots (4) and
contact forces (6), the normal force (2), the slip (2)."""

TRAINING_TEMPORARIES = 12
"""Numbers per training rollout and physics step held for a moment beside the two records."""

TEST_TEMPORARIES = 32
"""Numbers per test rollout and physics step held for a moment while a batch is judged."""

PROXY_FLOATS = 16
"""Numbers per test rollout and physics step more in the proxy world (``world=proxy``): its
delayed and noisy copies of the controls, while the sim trials' record is still held."""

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
    *,
    popsize: int,
    scenarios: int,
    trials: int,
    steps: int,
    weights: int,
    duration: float,
    proxy: bool = False,
) -> list[Arrays]:
    """The job's largest arrays, largest first.

    ``popsize`` R, ``scenarios`` S (1 for base), ``trials`` the test trials, ``steps`` the
    physics steps of one rollout, ``weights`` K·P, ``duration`` the policy's (s), ``proxy``
    whether the trials are tested in the proxy world too.
    """
    per_step = sum(ROLLOUT_FLOATS.values())
    test_floats = 2 * (per_step + DERIVED_FLOATS) + TEST_TEMPORARIES + proxy * PROXY_FLOATS
    batch = (popsize + 1) * scenarios
    frames = int(duration * FPS) + 1
    found = [
        Arrays(
            "training rollouts",
            batch * steps * (2 * per_step + TRAINING_TEMPORARIES) * _FLOAT,
            f"{batch} rollouts ((R + 1) x S) x {steps} steps x "
            f"{2 * per_step + TRAINING_TEMPORARIES} numbers",
            ("optimizer.popsize", "method.scenarios", "policy.duration"),
            "training",
        ),
        Arrays(
            "test rollouts",
            trials * steps * test_floats * _FLOAT,
            f"{trials} trials x {steps} steps x {test_floats} numbers",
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
    """Bytes of memory available to this process when called, or None where it cannot be read.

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

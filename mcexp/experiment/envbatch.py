"""A batch of :class:`~mcexp.experiment.env.InsertionEnv` replicas stepped as arrays.

Replicas of one environment (:meth:`~mcexp.experiment.env.InsertionEnv.replicas`) keep their
episodes in the rows of one :class:`Rows` (set-points planned and applied, the world's noise,
the physics states and sensor data of every physics step, the start, the latest set-points and
the latency), so that a policy step of the whole batch is a few NumPy operations on those
arrays rather than a few for each environment: the actions checked (:func:`advance_all`), the
set-points laid out after the world's latency and noise, the physics in one
``mujoco.rollout`` call on a :class:`Stepper` (or each environment's own, when it carries its
warm start), divergence judged, the running costs priced in one call of the batched cost
(:func:`running_costs`), and the observations and rewards made (:func:`conclude_all`).  An
environment stepped alone is a batch of one, through the same functions, so a replica's
episode is the one it steps alone, bit for bit (a test), and so is an episode before this
batching (the recorded PPO jobs retrain to the last bit).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from mcexp.core import costs
from mcexp.sim.rollout import MAX_CONTROL, MAX_SPEED

__all__ = ["DIVERGED_COST", "Rows", "Stepper", "advance_all", "conclude_all", "running_costs"]

InsertionEnv = Any
"""An :class:`mcexp.experiment.env.InsertionEnv` (that module imports this one, so this one
names the type without importing it: no import cycle, not even for the type checker)."""

DIVERGED_COST = 1e4
"""The cost of a diverged episode: of the order of the costliest failures of Table I's jobs
(a failed trial costs 850 to 16,000), so a diverging policy is never better off than a failing
one by much, and rewards stay on the cost's scale."""

_CTRL = int(mujoco.mjtState.mjSTATE_CTRL)
_FULL = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
OBS_BOUND = 1e6
"""Observations are clipped to ``±OBS_BOUND`` (m, N): far beyond a finite trial's values."""


class Rows:
    """The episodes of ``n`` replicas, one row each, allocated at the first reset (when the
    model's sizes are known): ``planned``, ``applied`` and ``noise`` ``(n, steps, nu)``,
    ``state`` ``(n, steps, nstate)``, ``sensors`` ``(n, steps, nsensordata)``, ``start``
    ``(n, nstate)``, ``u`` ``(n, nu)`` (the latest set-points) and ``latency`` ``(n,)``."""

    ARRAYS = ("planned", "applied", "noise", "state", "sensors", "start", "u", "latency")
    """The per-row arrays, each ``(n, ...)``."""

    def __init__(self, n: int):
        self.n = int(n)
        self.sizes: tuple | None = None

    def allocate(self, m: mujoco.MjModel, steps: int) -> None:
        """Make the arrays for episodes of ``steps`` physics steps of models like ``m`` (once;
        a model of other sizes is refused: the rows are replicas' of one scene)."""
        sizes = (steps, m.nu, mujoco.mj_stateSize(m, _FULL), m.nsensordata)
        if self.sizes == sizes:
            return
        if self.sizes is not None:
            raise ValueError(f"a model of sizes {sizes} in rows of {self.sizes} (not replicas)")
        self.sizes = sizes
        n, (steps, nu, nstate, nsensor) = self.n, sizes
        self.planned, self.applied, self.noise = (np.empty((n, steps, nu)) for _ in range(3))
        self.state = np.empty((n, steps, nstate))
        self.sensors = np.empty((n, steps, nsensor))
        self.start = np.empty((n, nstate))
        self.u = np.empty((n, nu))
        self.latency = np.zeros(n, dtype=np.intp)

    def copy_row(self, i: int, other: Rows, j: int) -> None:
        """Row ``j`` of ``other`` (an episode under way) into row ``i``."""
        if other.sizes is None:
            return
        self.allocate_like(other)
        for name in self.ARRAYS:
            getattr(self, name)[i] = getattr(other, name)[j]

    def allocate_like(self, other: Rows) -> None:
        """Make the arrays of ``other``'s sizes (once; rows of other sizes are refused)."""
        if self.sizes is None:
            self.sizes = other.sizes
            for name in self.ARRAYS:
                a = getattr(other, name)
                setattr(self, name, np.zeros((self.n, *a.shape[1:]), dtype=a.dtype))
        elif self.sizes != other.sizes:
            raise ValueError(f"rows of sizes {other.sizes} into rows of {self.sizes}")


class _Batch:
    """The rows, row indices and policy steps of a batch of environments of one :class:`Rows`
    (every environment reset, its episode running)."""

    def __init__(self, envs: Sequence[InsertionEnv]):
        first = envs[0]
        self.rows, self.first, self.b = first._rows, first, len(envs)
        if any(e._rows is not self.rows for e in envs):
            raise ValueError("the environments are not replicas of one (InsertionEnv.replicas)")
        self.index = np.fromiter((e._row for e in envs), np.intp, self.b)
        self.k = np.fromiter((e.k for e in envs), np.intp, self.b)
        s = first.span
        self.steps = self.k[:, None] * s + np.arange(s)  # (b, s): the policy step's physics steps
        self.at = self.index[:, None]


def _running_batch(envs: Sequence[InsertionEnv]) -> _Batch:
    """The batch, each environment checked to be reset and not ended (``RuntimeError``)."""
    for e in envs:
        if e._data is None:
            raise RuntimeError("step() before reset()")
        if e.k >= e.horizon:
            raise RuntimeError("step() after the episode ended: call reset()")
    return _Batch(envs)


def _checked(envs: Sequence[InsertionEnv], actions) -> np.ndarray:
    """``actions`` as ``(len(envs), 4)`` numbers in ``[−1, 1]`` (one-line ``ValueError``
    naming the first bad row otherwise)."""
    a = np.asarray(actions, dtype=float)
    if a.shape != (len(envs), 4):
        raise ValueError(f"actions of shape {a.shape}: must be ({len(envs)}, 4)")
    good = (np.abs(a) <= 1.0).all(axis=1)  # NaN fails the comparison too
    if not good.all():
        row = a[np.flatnonzero(~good)[0]]
        why = "not finite" if not np.isfinite(row).all() else "outside the action space"
        raise ValueError(f"action={row.tolist()}: {why}; must be 4 numbers in [-1, 1]")
    return a


def _begin(batch: _Batch, a: np.ndarray) -> None:
    """Lay out the policy step's set-points for the checked actions ``a`` as applied, after
    each world's latency and noise (the zero-order hold)."""
    r, e, at, steps = batch.rows, batch.first, batch.at, batch.steps
    if e.residual:  # an offset from the straight insertion's set-point of each interval
        intervals = batch.k[:, None] * e.hold + np.arange(1, e.hold + 1)  # (b, hold)
        u = e.straight[intervals] + (a * e.max_step)[:, None]
    else:  # the step's motion, held
        u = (r.u[batch.index] + a * e.max_step)[:, None]
    r.u[batch.index] = u[:, -1]
    held = np.repeat(u, e.substeps, axis=1) if u.shape[1] > 1 else u  # (b, span or 1, nu)
    r.planned[at, steps] = held
    latency = r.latency[batch.index]
    if not latency.any():
        r.applied[at, steps] = held + r.noise[at, steps]
        return
    delayed = steps - latency[:, None]
    delivered = np.where(
        (delayed >= 0)[..., None], r.planned[at, np.maximum(delayed, 0)], e.sim.u0.ravel()
    )
    r.applied[at, steps] = delivered + r.noise[at, steps]


def _starts(batch: _Batch) -> np.ndarray:
    """Each environment's state before its policy step ``(b, nstate)``."""
    r, first = batch.rows, batch.steps[:, 0]
    last = r.state[batch.index, np.maximum(first - 1, 0)]
    return np.where((first == 0)[:, None], r.start[batch.index], last)


def _diverged(batch: _Batch) -> np.ndarray:
    """Whether each environment's policy step diverged (a non-finite state, a watched speed or
    a control past the simulator's limits)."""
    r, at, steps = batch.rows, batch.at, batch.steps
    block = r.state[at, steps]  # (b, s, nstate)
    finite = np.isfinite(block).all(axis=(1, 2))
    speed = np.abs(block[:, :, batch.first._watched]).max(axis=(1, 2))  # NaN: not <= below
    control = np.abs(r.applied[at, steps]).max(axis=(1, 2))
    return ~finite | ~((speed <= MAX_SPEED) & (control <= MAX_CONTROL))


def advance_all(
    envs: Sequence[InsertionEnv], actions, stepper: Stepper | None = None
) -> list[bool]:
    """:meth:`InsertionEnv.advance` for every environment (replicas of one) with its row of
    ``actions``: every action checked first (nothing is stepped if one is bad), then the
    set-points, then the physics: in one call on ``stepper`` (environments with
    ``carry_warm_start=False``), or one environment after another (without a stepper, or for
    environments that carry their warm start).  Returns whether each diverged.  The
    environments must be distinct episodes (replicas, not one twice)."""
    if len({id(e) for e in envs}) != len(envs):
        raise ValueError("advance_all: an environment appears twice in the batch")
    a = _checked(envs, actions)
    batch = _running_batch(envs)
    _begin(batch, a)
    if stepper is not None and not any(e.carry_warm_start for e in envs):
        stepper.simulate(envs, batch)
    else:
        for e in envs:
            e._simulate()
    diverged = _diverged(batch)
    for e in envs:
        e.k += 1
    return diverged.tolist()


def running_costs(envs: Sequence[InsertionEnv]) -> np.ndarray:
    """The running cost of each environment's latest step, ``(len(envs),)``: the friction,
    squeeze and stability terms of Eq. J_i at the last physics state of each of the step's
    ``hold`` intervals, times ``policy.dt``, summed (:func:`mcexp.core.costs.total_cost`'s
    integrands, priced for every environment and interval in one call; a test checks an
    episode's sum against the whole cost).  The environments are replicas of one (scene and
    cost)."""
    batch = _Batch(envs)
    first, r = batch.first, batch.rows
    p, scene, h = first.cost, first.scene, first.hold
    ends = (batch.k - 1)[:, None] * first.span + np.arange(1, h + 1) * first.substeps - 1
    z = r.state[batch.at, ends][..., first.sim.layout.object].reshape(-1, 1, 3)
    u = r.applied[batch.at, ends].reshape(-1, 1, 2, 2)
    a = p.alpha
    with np.errstate(invalid="ignore", over="ignore"):
        friction, squeeze, stability = costs.running_integrands(
            z, u, points=scene.points, normals=scene.normals, k=scene.params.kc, params=p
        )
        total = (first.dt * (a[1] * friction + a[2] * squeeze + a[3] * stability)).reshape(-1, h)
    return np.minimum(total, costs.COST_CAP).sum(axis=1)


def observations(e: InsertionEnv, u, state, sensors, k) -> np.ndarray:
    """The observations ``(b, 16)`` (float32) of replicas of ``e`` at set-points ``u (b, 4)``,
    physics states ``(b, nstate)``, sensor data ``(b, nsensordata)`` and policy steps ``k``
    (the environment's module docstring lists them)."""
    lay, u0 = e.sim.layout, e._u0
    b = len(state)
    obs = np.empty((b, 16))
    np.subtract(u, u0, out=obs[:, 0:4])
    np.subtract(state[:, lay.pads].reshape(b, 4), u0, out=obs[:, 4:8])
    force = sensors[:, lay.force]  # (b, 2, 3) in each contact's frame
    np.abs(force[:, :, 0], out=obs[:, 8:10])
    np.hypot(force[:, :, 1], force[:, :, 2], out=obs[:, 10:12])
    obs[:, 12:15] = e.estimate
    obs[:, 15] = np.asarray(k) / e.horizon
    obs[np.isnan(obs)] = 0.0
    np.clip(obs, -OBS_BOUND, OBS_BOUND, out=obs)
    return obs.astype(np.float32)


def conclude_all(envs: Sequence[InsertionEnv], diverged, running):
    """:meth:`InsertionEnv.conclude` for every environment (replicas of one) after
    :func:`advance_all`: ``(observations (b, 16), rewards (b,), dones (b,), infos)``, an
    ended episode's judgement in its ``info`` (its terminal cost taken from its reward)."""
    batch = _Batch(envs)
    first, r = batch.first, batch.rows
    diverged = np.asarray(diverged, dtype=bool)
    last = batch.k * first.span - 1
    obs = observations(
        first, r.u[batch.index], r.state[batch.index, last], r.sensors[batch.index, last], batch.k
    )
    rewards = np.where(diverged, -DIVERGED_COST, -np.asarray(running, dtype=float))
    dones = diverged | (batch.k == first.horizon)
    infos: list[dict] = [{} for _ in envs]
    for i in np.flatnonzero(dones):
        infos[i] = envs[i]._finish(bool(diverged[i]))
        if not diverged[i]:
            rewards[i] -= infos[i]["terminal_cost"]
    return obs, rewards, dones, infos


class Stepper:
    """The physics of a batch of environments' policy step in **one** ``mujoco.rollout`` call:
    every environment's model, its last state and its step's set-points, from a zero warm
    start (the environments' ``carry_warm_start=False``), on ``threads`` threads of MuJoCo's
    own pool.  The trajectories do not depend on the threads or on the batch: each is the one
    its environment steps alone.  A context manager; :meth:`close` ends its threads."""

    def __init__(self, threads: int = 1):
        if int(threads) < 1:
            raise ValueError(f"threads={threads!r}: must be at least 1")
        self.threads = int(threads)
        self._rollout = mj_rollout.Rollout(nthread=0 if self.threads == 1 else self.threads)
        self._datas: list[mujoco.MjData] = []
        self._sizes: tuple | None = None

    def simulate(self, envs: Sequence[InsertionEnv], batch: _Batch | None = None) -> None:
        """Fill each environment's states and sensor data of its step (after the set-points
        are laid out; ``batch``: the environments' :class:`_Batch`, made when not given)."""
        if any(e.carry_warm_start for e in envs):
            raise ValueError("Stepper: the environments carry their warm start (step them alone)")
        batch = _running_batch(envs) if batch is None else batch
        r, first = batch.rows, batch.first
        if r.sizes != self._sizes:
            self._sizes = r.sizes
            self._datas = [mujoco.MjData(first._model) for _ in range(self.threads)]
        s, b, nstate, nsensor = first.span, batch.b, r.state.shape[2], r.sensors.shape[2]
        state = np.empty((b, s, nstate))
        sensors = np.empty((b, s, nsensor))
        self._rollout.rollout(
            [e._model for e in envs],
            self._datas,
            _starts(batch),
            r.applied[batch.at, batch.steps],
            control_spec=_CTRL,
            skip_checks=True,
            nstep=s,
            initial_warmstart=np.zeros((b, first._model.nv)),
            state=state,
            sensordata=sensors,
            chunk_size=None,
        )
        r.state[batch.at, batch.steps] = state
        r.sensors[batch.at, batch.steps] = sensors

    def close(self) -> None:
        self._rollout.close()

    def __enter__(self) -> Stepper:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

"""Batched open-loop simulation of a scene with ``mujoco.rollout``, and what it records.

Controls are open loop (a DMP fixes ``u(t)`` before the rollout starts), so a whole batch of
rollouts goes to MuJoCo's C++ rollout at once, one ``MjData`` per thread; Python never loops
over time steps.  Each batch entry has its own fixture (hole) pose, set as a model parameter on
a copy of the compiled model, so no recompilation happens.  :meth:`Simulator.rollout_reference`
is the slow twin (``mj_step`` in a Python loop) that the tests compare against.

Every rollout starts from the same settled grasp: the object held still at
:meth:`~mcexp.sim.scene.Scene.start_pose` while the pads, pushed toward controls ``squeeze`` inside
the grasp faces, come to rest against it.  The object is then released at ``t = 0``.  A
rollout with other physics starts from that settled grasp too, with its object shifted by its
grasp offset and its pads relaxed for :data:`RESETTLE_TIME` under its own physics, the object
held still (a shorter settle: the pads start at rest near their new rest).
"""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass
from functools import cached_property

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from mcexp.core import model as quasistatic
from mcexp.core.world import TrialPhysics, delay, setpoint_noise
from mcexp.sim.scene import Scene

__all__ = ["MAX_SPEED", "RESETTLE_TIME", "Simulator", "Trajectories"]

_FULL = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)

MAX_SPEED = 50.0
"""A rollout in which the object or a pad pivot moves faster than this (m/s, or rad/s for the
object's hinge) is flagged as diverged.  A thin handle that rotates away from an unstable
grasp spins at up to 17 rad/s at a 0.5 ms step and 22 rad/s at 2.5 ms: real motion, so the
bound sits well above it; a diverging simulation runs far past it or to NaN.  The pads' free
hinges are not watched: a pad that lost contact may spin freely without anything being
wrong."""


RESETTLE_TIME = 0.1
"""Seconds a rollout with other physics re-settles its pads from the model's settled grasp
(the pads' slowest time constant is about 20 ms, so this is five of them)."""

_HOLD = 1e12
"""N s/m (N m s/rad): the joint damping that holds the object still while pads re-settle."""

MAX_CONTROL = 1e10
"""MuJoCo's ``mjMAXVAL``: larger or non-finite controls are zeroed with a BADCTRL warning, so a
rollout that contains any is flagged as diverged."""


@dataclass
class Trajectories:
    """What a batch of ``B`` rollouts of ``n`` steps recorded (after each step).

    Stored: ``time (n,)``; ``controls (B, n, 2, 2)`` the targets ``u_i`` as applied (after a
    world's latency and set-point noise); ``fixture (B, 3)`` the hole poses; ``diverged (B,)``;
    ``state (B, n, nstate)`` MuJoCo's full physics state and ``sensordata (B, n, nsensor)``, for
    replay and rendering; ``physics`` each rollout's, if not the model's. Derived on first use
    (views or cached arrays): ``z (B, n, 3)`` the object pose (the paper's ``z``); ``pivots (B,
    n, 2, 2)`` the simulated pad pivots; ``contacts (B, n, 2, 2)`` the model's contact points
    ``c_i(z)`` (Eq. arm2center); ``normal_force (B, n, 2)`` and ``tangential_force (B, n, 2)``
    the magnitudes of the pad–object contact force's components (N); ``slip (B, n, 2)`` the
    pivot distance to ``c_i(z)``.
    """

    time: np.ndarray
    controls: np.ndarray
    fixture: np.ndarray
    diverged: np.ndarray
    state: np.ndarray
    sensordata: np.ndarray
    layout: _Layout
    physics: TrialPhysics | None = None

    @cached_property
    def z(self) -> np.ndarray:
        return self.state[..., self.layout.object]

    @cached_property
    def pivots(self) -> np.ndarray:
        return self.state[..., self.layout.pads]

    @cached_property
    def contacts(self) -> np.ndarray:
        return quasistatic.contact_points(self.z, self.layout.points)

    @cached_property
    def _force(self) -> np.ndarray:
        return self.sensordata[..., self.layout.force]  # (B, n, 2, 3) in the contact frame

    @cached_property
    def normal_force(self) -> np.ndarray:
        return np.abs(self._force[..., 0])

    @cached_property
    def tangential_force(self) -> np.ndarray:
        return np.hypot(self._force[..., 1], self._force[..., 2])

    @cached_property
    def slip(self) -> np.ndarray:
        d = self.pivots - self.contacts
        with np.errstate(invalid="ignore", over="ignore"):
            return np.hypot(d[..., 0], d[..., 1])


@dataclass(frozen=True)
class _Layout:
    """Where the recorded quantities sit in MuJoCo's state and sensor vectors."""

    object: slice | np.ndarray
    pads: np.ndarray
    force: np.ndarray
    watched: np.ndarray
    qvel: slice
    points: np.ndarray
    object_dof: slice | np.ndarray


def _as_slice(index: np.ndarray) -> slice | np.ndarray:
    """A slice (a view, no copy) where the indices are consecutive."""
    index = np.asarray(index)
    if index.ndim == 1 and np.all(np.diff(index) == 1):
        return slice(int(index[0]), int(index[-1]) + 1)
    return index


class Simulator:
    """Batched rollouts of one scene.

    Args:
        scene: the compiled scene.
        nthread: MuJoCo threads (one ``MjData`` each); default: the number of cores.
    """

    def __init__(self, scene: Scene, *, nthread: int | None = None):
        self.scene = scene
        self.nthread = int(nthread or os.cpu_count() or 1)
        m = scene.model
        watched = ["object_x", "object_z", "object_theta", "pad1_x", "pad1_z", "pad2_x", "pad2_z"]
        self._layout = _Layout(
            object=_as_slice(1 + scene.object_qpos),
            pads=1 + scene.pad_qpos,
            force=np.array([int(m.sensor(f"pad{k}_contact").adr[0]) for k in (1, 2)])[:, None]
            + np.arange(3),
            watched=np.array([scene.qvel_index(j) for j in watched]),
            qvel=slice(1 + m.nq, 1 + m.nq + m.nv),
            points=scene.points,
            object_dof=_as_slice([scene.qvel_index(f"object_{a}") for a in ("x", "z", "theta")]),
        )
        self._models: dict[bytes, mujoco.MjModel] = {}
        self._starts: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}
        self._data = [mujoco.MjData(m) for _ in range(self.nthread)]
        self._pool = mj_rollout.Rollout(nthread=self.nthread if self.nthread > 1 else 0)
        self.u0, self.initial_state, self.initial_warmstart = self._settle()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.close()
            self._pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    @property
    def layout(self) -> _Layout:
        """Where the recorded quantities sit in MuJoCo's state and sensor vectors."""
        return self._layout

    @property
    def z0(self) -> np.ndarray:
        """Object pose at the start of every rollout."""
        return self.initial_state[self._layout.object].copy()

    def _settle(self):
        """Pads come to rest squeezing the object, which is held still at the start pose."""
        scene, p = self.scene, self.scene.params
        m = self._model_for(scene.nominal_pose())
        d = mujoco.MjData(m)
        z0 = scene.start_pose()
        c = quasistatic.contact_points(z0, scene.points)
        u0 = scene.grasp_controls(z0)
        obj = scene.object_qpos
        d.qpos[obj] = z0
        d.qpos[scene.pad_qpos] = c
        d.ctrl[:] = u0.ravel()
        obj_dof = [scene.qvel_index(f"object_{a}") for a in ("x", "z", "theta")]
        for _ in range(max(1, round(p.settle_time / p.timestep))):
            mujoco.mj_step(m, d)
            d.qpos[obj] = z0
            d.qvel[obj_dof] = 0.0
        d.qvel[:] = 0.0
        d.time = 0.0
        mujoco.mj_forward(m, d)
        state = np.empty(mujoco.mj_stateSize(m, _FULL))
        mujoco.mj_getState(m, d, state, _FULL)
        return u0, state, d.qacc_warmstart.copy()

    def _model_for(self, pose, physics: TrialPhysics | None = None, i: int = 0):
        """A copy of the model with the fixture at ``pose`` and trial ``i`` of ``physics``."""
        pose = np.asarray(pose, dtype=float)
        nominal = physics is None or physics.is_nominal(i)
        key = pose.tobytes() + (b"" if nominal else physics.row_key(i))
        if key not in self._models:
            if len(self._models) > 4096:
                self._models.clear()
            m = copy.copy(self.scene.model)
            self.scene.set_fixture(m, pose)
            if not nominal:
                self.scene.set_physics(
                    m,
                    pad_mu=physics.pad_mu[i],
                    hole_mu=physics.hole_mu[i],
                    kc=physics.kc[i],
                    damping=physics.damping[i],
                    mass=physics.mass[i],
                )
            self._models[key] = m
        return self._models[key]

    def _model_and_start(self, pose, physics: TrialPhysics | None = None, i: int = 0):
        """:meth:`_model_for` and its settled start ``(state, warmstart)``: the model's
        own start when the physics is the model's."""
        m = self._model_for(pose, physics, i)
        if physics is None or physics.is_nominal(i):
            return m, (self.initial_state, self.initial_warmstart)
        row = physics.row_key(i)
        if row not in self._starts:
            self._resettle([pose], physics, [i])
        return m, self._starts[row]

    def start(self, pose, physics: TrialPhysics | None = None, i: int = 0):
        """What a rollout with the fixture at ``pose`` and trial ``i`` of ``physics`` starts
        from: ``(model, state, warmstart)``, the model's copy and its settled start (a
        stepping loop of its own, e.g. a Gymnasium environment, steps from there as
        :meth:`rollout_reference` does)."""
        m, (state, warmstart) = self._model_and_start(np.asarray(pose, dtype=float), physics, i)
        return m, state, warmstart

    def record(self, state, sensordata, controls, poses, physics=None) -> Trajectories:
        """:class:`Trajectories` of states ``(B, n, nstate)`` and sensor data ``(B, n,
        nsensor)`` recorded after each step of ``controls (B, n, K)`` as applied, with fixture
        ``poses (B, 3)``: what :meth:`rollout` returns for the same arrays."""
        return self._record(
            np.asarray(state), np.asarray(sensordata), np.asarray(controls), poses, physics
        )

    def _resettle(self, poses, physics: TrialPhysics, index) -> None:
        """Settled starts of the trials ``index`` of ``physics`` whose physics is not the
        model's and not settled before, all in one batch.

        Each starts from the model's settled grasp with its object ``grasp`` lower (m along
        the peg; the start is level), and its pads relax for :data:`RESETTLE_TIME` under the
        trial's physics while the object is held: a joint damping of :data:`_HOLD` on the
        object's three joints (integrated implicitly) lets a 1 N load move it by 1e-12 m/s.
        The object's pose and every velocity are then reset exactly, as in the first settle.
        """
        todo: dict[bytes, int] = {}
        for i in index:
            if not physics.is_nominal(i):
                row = physics.row_key(i)
                if row not in self._starts and row not in todo:
                    todo[row] = i
        if not todo:
            return
        if len(self._starts) + len(todo) > 4096:
            self._starts.clear()
        lay, scene = self._layout, self.scene
        models, states = [], []
        first = {int(i): k for k, i in reversed(list(enumerate(index)))}
        for i in todo.values():
            m = self._model_for(poses[first[i]], physics, i)
            state = self.initial_state.copy()
            state[lay.object] = scene.start_pose() - np.array([0, physics.grasp[i], 0])
            models.append(m)
            states.append(state)
        steps = max(1, round(RESETTLE_TIME / scene.params.timestep))
        controls = np.broadcast_to(self.u0.ravel(), (len(models), steps, scene.model.nu))
        damping = self.scene.model.dof_damping[lay.object_dof].copy()
        try:
            for m in models:  # held for the settle only (the models are this simulator's own)
                m.dof_damping[lay.object_dof] = _HOLD
            final, _ = self._pool.rollout(
                models,
                self._data,
                np.stack(states),
                np.ascontiguousarray(controls),
                initial_warmstart=self.initial_warmstart[None],
            )
        finally:
            for m in models:
                m.dof_damping[lay.object_dof] = damping
        for (row, i), state in zip(todo.items(), final[:, -1], strict=True):
            state = state.copy()
            state[0] = 0.0  # time
            state[lay.object] = scene.start_pose() - np.array([0, physics.grasp[i], 0])
            state[lay.qvel] = 0.0
            self._starts[row] = (state, self.initial_warmstart)

    def _inputs(self, controls, fixture_poses, physics: TrialPhysics | None):
        controls = np.asarray(controls, dtype=float)
        nu = self.scene.model.nu
        if controls.ndim != 3 or controls.shape[-1] != nu:
            raise ValueError(f"controls must have shape (B, n_steps, {nu}), got {controls.shape}")
        poses = np.broadcast_to(np.asarray(fixture_poses, dtype=float), (controls.shape[0], 3))
        if physics is not None:
            if len(physics) != controls.shape[0]:
                raise ValueError(
                    f"physics has {len(physics)} trials for {controls.shape[0]} rollouts"
                )
            controls = delay(controls, physics.latency, self.u0.ravel())
            controls = controls + setpoint_noise(
                controls.shape, physics.noise_seed, physics.noise_std
            )
        return np.ascontiguousarray(controls), np.array(poses)

    def _batch(self, poses, physics: TrialPhysics | None):
        if physics is not None:
            self._resettle(poses, physics, range(len(poses)))
        models, states, warm = [], [], []
        for i, pose in enumerate(poses):
            m, (s, w) = self._model_and_start(pose, physics, i)
            models.append(m)
            states.append(s)
            warm.append(w)
        if physics is None or all(s is self.initial_state for s in states):
            return models, self.initial_state[None], self.initial_warmstart[None]
        return models, np.stack(states), np.stack(warm)

    def rollout(self, controls, fixture_poses, physics: TrialPhysics | None = None) -> Trajectories:
        """Simulate ``controls (B, n_steps, K)`` with fixture poses ``(B, 3)`` or ``(3,)``
        and, optionally, each rollout's own ``physics`` (``B`` trials)."""
        controls, poses = self._inputs(controls, fixture_poses, physics)
        models, initial, warmstart = self._batch(poses, physics)
        state, sensordata = self._pool.rollout(
            models, self._data, initial, controls, initial_warmstart=warmstart
        )
        return self._record(state, sensordata, controls, poses, physics)

    def rollout_reference(
        self, controls, fixture_poses, physics: TrialPhysics | None = None
    ) -> Trajectories:
        """The slow twin of :meth:`rollout`: one rollout at a time, ``mj_step`` in Python."""
        controls, poses = self._inputs(controls, fixture_poses, physics)
        b, n, _ = controls.shape
        state = np.empty((b, n, self.initial_state.size))
        sensordata = np.empty((b, n, self.scene.model.nsensordata))
        for i in range(b):
            m, (start, warm) = self._model_and_start(poses[i], physics, i)
            d = mujoco.MjData(m)
            mujoco.mj_setState(m, d, start, _FULL)
            d.qacc_warmstart[:] = warm
            for k in range(n):
                d.ctrl[:] = controls[i, k]
                mujoco.mj_step(m, d)
                mujoco.mj_getState(m, d, state[i, k], _FULL)
                sensordata[i, k] = d.sensordata
        return self._record(state, sensordata, controls, poses, physics)

    def _record(self, state, sensordata, controls, poses, physics=None) -> Trajectories:
        b, n, _ = controls.shape
        lay = self._layout
        qvel = state[..., lay.qvel]
        speed = np.maximum(qvel.max(axis=1), -qvel.min(axis=1))[:, lay.watched].max(axis=-1)
        bad_control = ~(np.abs(controls) <= MAX_CONTROL).all(axis=(1, 2))
        finite = np.isfinite(state[:, -1]).all(axis=-1)  # NaN persists once it appears
        return Trajectories(
            time=state[0, :, 0].copy(),
            controls=controls.reshape(b, n, 2, 2),
            fixture=poses,
            diverged=~finite | ~(speed <= MAX_SPEED) | bad_control,
            state=state,
            sensordata=sensordata,
            layout=lay,
            physics=physics,
        )

"""Batched open-loop simulation of a scene with ``mujoco.rollout``, and what it records.

Controls are open loop (a DMP fixes ``u(t)`` before the rollout starts), so a whole batch of
rollouts goes to MuJoCo's C++ rollout at once, one ``MjData`` per thread; Python never loops
over time steps.  Each batch entry has its own fixture (hole) pose, set as a model parameter on
a copy of the compiled model, so no recompilation happens.  :meth:`Simulator.rollout_reference`
is the slow twin (``mj_step`` in a Python loop) that the tests compare against.

Every rollout starts from the same settled grasp: the object held still at
:meth:`~mcexp.scene.Scene.start_pose` while the pads, pushed toward controls ``squeeze`` inside
the grasp faces, come to rest against it.  The object is then released at ``t = 0``.
"""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass
from functools import cached_property

import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from mcexp import model as qs
from mcexp.scene import Scene

__all__ = ["MAX_SPEED", "Simulator", "Trajectories"]

_FULL = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)

MAX_SPEED = 20.0
"""A rollout in which the object or a pad pivot moves faster than this (m/s, or rad/s for the
object's hinge) is flagged as diverged.  The pads' free hinges are not watched: a pad that lost
contact may spin freely without anything being wrong."""

MAX_CONTROL = 1e10
"""MuJoCo's ``mjMAXVAL``: larger or non-finite controls are zeroed with a BADCTRL warning, so a
rollout that contains any is flagged as diverged."""


@dataclass
class Trajectories:
    """What a batch of ``B`` rollouts of ``n`` steps recorded (after each step).

    Stored: ``time (n,)``; ``controls (B, n, 2, 2)`` the targets ``u_i``; ``fixture (B, 3)`` the
    hole poses; ``diverged (B,)``; ``state (B, n, nstate)`` MuJoCo's full physics state and
    ``sensordata (B, n, nsensor)``, for replay and rendering.  Derived on first use (views or
    cached arrays): ``z (B, n, 3)`` the object pose (the paper's ``z``); ``pivots
    (B, n, 2, 2)`` the simulated pad pivots; ``contacts (B, n, 2, 2)`` the model's contact
    points ``c_i(z)`` (Eq. arm2center); ``normal_force (B, n, 2)`` and ``tangential_force
    (B, n, 2)`` the magnitudes of the pad–object contact force's components (N); ``slip
    (B, n, 2)`` the pivot distance to ``c_i(z)``.
    """

    time: np.ndarray
    controls: np.ndarray
    fixture: np.ndarray
    diverged: np.ndarray
    state: np.ndarray
    sensordata: np.ndarray
    layout: _Layout

    @cached_property
    def z(self) -> np.ndarray:
        return self.state[..., self.layout.object]

    @cached_property
    def pivots(self) -> np.ndarray:
        return self.state[..., self.layout.pads]

    @cached_property
    def contacts(self) -> np.ndarray:
        return qs.contact_points(self.z, self.layout.points)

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
        )
        self._models: dict[bytes, mujoco.MjModel] = {}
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
    def z0(self) -> np.ndarray:
        """Object pose at the start of every rollout."""
        return self.initial_state[self._layout.object].copy()

    def _settle(self):
        """Pads come to rest squeezing the object, which is held still at the start pose."""
        scene, p = self.scene, self.scene.params
        m = self._model_for(scene.nominal_pose())
        d = mujoco.MjData(m)
        z0 = scene.start_pose()
        c = qs.contact_points(z0, scene.points)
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

    def _model_for(self, pose) -> mujoco.MjModel:
        pose = np.asarray(pose, dtype=float)
        key = pose.tobytes()
        if key not in self._models:
            if len(self._models) > 4096:
                self._models.clear()
            m = copy.copy(self.scene.model)
            self.scene.set_fixture(m, pose)
            self._models[key] = m
        return self._models[key]

    def _inputs(self, controls, fixture_poses):
        controls = np.asarray(controls, dtype=float)
        nu = self.scene.model.nu
        if controls.ndim != 3 or controls.shape[-1] != nu:
            raise ValueError(f"controls must have shape (B, n_steps, {nu}), got {controls.shape}")
        poses = np.broadcast_to(np.asarray(fixture_poses, dtype=float), (controls.shape[0], 3))
        return np.ascontiguousarray(controls), np.array(poses)

    def rollout(self, controls, fixture_poses) -> Trajectories:
        """Simulate ``controls (B, n_steps, K)`` with fixture poses ``(B, 3)`` or ``(3,)``."""
        controls, poses = self._inputs(controls, fixture_poses)
        models = [self._model_for(pose) for pose in poses]
        state, sensordata = self._pool.rollout(
            models,
            self._data,
            self.initial_state[None],
            controls,
            initial_warmstart=self.initial_warmstart[None],
        )
        return self._record(state, sensordata, controls, poses)

    def rollout_reference(self, controls, fixture_poses) -> Trajectories:
        """The slow twin of :meth:`rollout`: one rollout at a time, ``mj_step`` in Python."""
        controls, poses = self._inputs(controls, fixture_poses)
        b, n, _ = controls.shape
        state = np.empty((b, n, self.initial_state.size))
        sensordata = np.empty((b, n, self.scene.model.nsensordata))
        for i in range(b):
            m = self._model_for(poses[i])
            d = mujoco.MjData(m)
            mujoco.mj_setState(m, d, self.initial_state, _FULL)
            d.qacc_warmstart[:] = self.initial_warmstart
            for k in range(n):
                d.ctrl[:] = controls[i, k]
                mujoco.mj_step(m, d)
                mujoco.mj_getState(m, d, state[i, k], _FULL)
                sensordata[i, k] = d.sensordata
        return self._record(state, sensordata, controls, poses)

    def _record(self, state, sensordata, controls, poses) -> Trajectories:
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
        )

"""The planar scenes in Drake, the paper's own simulator: a cross-simulator check of MuJoCo's.

The paper ran its experiments in Drake (Section V).  This module builds the same planar scene
as :mod:`mcexp.sim.scene`, from the same :class:`~mcexp.core.params.SceneParams`, as a
discrete :class:`pydrake.multibody.plant.MultibodyPlant`, drives it with the same set points
``u = (u1x, u1z, u2x, u2z)`` and judges its last state with the project's own
:func:`mcexp.sim.success.judge`.  It needs the ``drake`` extra (``pip install -e
'.[drake]'``); without it, building a scene raises a one-line :class:`DrakeMissing`.

The plane.  Drake's world ``x–y`` plane is the paper's ``(x, y)`` plane (MuJoCo's ``x–z``),
with gravity along ``−y`` and ``θ`` about ``+z`` (counter-clockwise, the paper's).  The
extrusion (``thickness``) runs along ``z``; nothing moves out of the plane.

Bodies.

- ``object``: the grasp block and its peg(s), one rigid body on a :class:`PlanarJoint`
  ``(x, y, θ)`` whose frame is the grasp centre, so the model's contact points are
  ``(∓r, 0)`` (Eq. arm2center).  Its mass and rotational inertia are those of the boxes at one
  uniform density, as MuJoCo computes them.
- ``pad1``, ``pad2``: a flat pad on a prismatic ``x`` joint, a prismatic ``y`` joint and a free
  revolute joint, all at the pad's pivot on its outer face (the paper's ``c_i``).  The two
  prismatic joints carry PD-controlled actuators of gain ``k_c`` and damping ``damping``, whose
  desired positions are the controls ``u_i`` and desired velocities zero: the impedance spring
  ``f_i = k_c (u_i − c_i) − d ċ_i`` of Eq. f_i, integrated implicitly by Drake's SAP solver as
  MuJoCo's ``implicitfast`` integrates its position servos.  The pads feel no gravity (MuJoCo's
  ``gravcomp``).  Two carriage bodies of
  :data:`~mcexp.studies.drake_plant.CARRIAGE_MASS` sit between the joints (Drake needs a body
  per joint); the hinge's damping and armature are the MuJoCo scene's, the
  armature added to the pad's rotational inertia (the hinge is the pad's only rotation, so the
  two are the same inertia in joint space).
- the fixture: the boxes of :func:`mcexp.sim.scene._add_fixture` (per wall a lower block, an
  upper block and a 45° slab whose face is the chamfer, a floor), read from the compiled
  MuJoCo model so that both simulators collide the same boxes, welded to the world at the
  hole pose, with the bore entrance at the fixture frame; and MuJoCo's ground, below, that
  catches a dropped object.

Contact.  Drake's **hydroelastic** contact (``kHydroelasticWithFallback``) with the SAP
discrete solver: the object's boxes are compliant (modulus
:data:`~mcexp.studies.drake_plant.HYDROELASTIC_MODULUS`), the pads, the fixture and the ground
rigid.  Every contact of this scene is box on box, and most are face on face: a pad flat on
the grasp face, a peg's side flat on a bore wall.  Point contact reduces a face-on-face box
pair to one point, wherever the penetration query puts it, so a pad on its free hinge gets a
torque that depends on that choice; hydroelastic contact spreads the force over the overlap as
a pressure field whose centre of pressure lies where the overlap is, as a face's does.
Measured with point contact instead (Drake's default point stiffness, everything else equal):
each pad sinks 20.5 mm into the grasp block and presses 4.5 N instead of 25 N, and the
straight insertion at zero offset ends ``dropped`` on all three pih chamfers and on mmpih; a
stiffness could be tuned, but the one-point pair would stay.  The modulus lets the pads sink
0.5 mm into the grasp (MuJoCo's ``contact_timeconst`` asks for "well under a millimetre").
Friction: Drake combines two geometries' coefficients as ``2 μ1 μ2 / (μ1 + μ2)``; the grasp
block and the pads both carry ``mu`` and the pegs and the fixture ``mu_hole``, and collision
filters let the pads touch the grasp block only and the fixture the pegs only (as MuJoCo's
contact bits do), so every such contact gets exactly the scene's coefficient.  The ground,
which only a dropped object reaches, carries ``mu_hole``.

A rollout, like :meth:`mcexp.sim.rollout.Simulator.rollout`'s, starts from a settled grasp:
the object locked at :meth:`~mcexp.sim.scene.Scene.start_pose` while the pads, pushed toward
controls ``squeeze`` inside the grasp faces, come to rest against it for ``settle_time``; then
the object is released and each physics step applies one set point.  The plant itself is
built in :mod:`mcexp.studies.drake_plant`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from mcexp.core import model as quasistatic
from mcexp.core.params import TASKS, SceneParams
from mcexp.sim.rollout import MAX_CONTROL, MAX_SPEED
from mcexp.sim.scene import Scene, build_scene
from mcexp.sim.success import Outcome, SuccessCriteria, judge

__all__ = [
    "INSTALL",
    "REFINE",
    "DrakeMissing",
    "DrakeScene",
    "DrakeTrajectories",
    "job_controls",
    "physics_controls",
    "simulate_job",
    "straight_controls",
]

INSTALL = "pip install -e '.[drake]'"
"""What installs the ``drake`` extra."""


REFINE = 2
"""How many times a trial whose SAP solve fails is run again at half the step (2: down to a
quarter): a fallback, so that a solver failure is not read as the policy's.  With the
carriages of :data:`~mcexp.studies.drake_plant.CARRIAGE_MASS` the trials that had failed ran
through at the scene's step; the study's tables count the trials that needed it."""

_MAX_PLANTS = 256
"""Plants (one per fixture pose) a scene keeps before it starts afresh: building one takes
about 20 ms, so a grid of poses need not hold them all."""


class DrakeMissing(ImportError):
    """The ``drake`` extra is not installed; the message says how to install it."""


def _pydrake():
    """The pydrake modules this file uses, or a one-line :class:`DrakeMissing`."""
    try:
        import pydrake.geometry
        import pydrake.math
        import pydrake.multibody.plant
        import pydrake.multibody.tree
        import pydrake.systems.analysis
        import pydrake.systems.framework
    except ImportError:
        raise DrakeMissing(f"the Drake scene needs the drake extra (pydrake): {INSTALL}") from None
    return pydrake


# --------------------------------------------------------------------------------------------
# Controls: the straight insertion and a job folder's policy, at the physics rate.


def physics_controls(dmp, theta, u0, goal, timestep: float) -> np.ndarray:
    """Set points ``(n, 4)`` at the physics rate of ``dmp`` (a DMP or a set-point policy) at
    weights ``theta``: ``u(t_1) … u(T)``, each held for ``dt / timestep`` steps, as
    :meth:`mcexp.experiment.objective.Objective.controls` applies them."""
    ratio = dmp.dt / timestep
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ValueError(
            f"policy dt ({dmp.dt}) must be a whole multiple of the timestep ({timestep})"
        )
    u = dmp.rollout(np.asarray(theta, dtype=float), np.ravel(u0), np.ravel(goal))[1:]
    return np.repeat(u, round(ratio), axis=0)


def straight_controls(params: SceneParams, policy: dict | None = None) -> np.ndarray:
    """The straight insertion's set points ``(n, 4)``: the DMP at Θ = 0 (``method=straight``)
    from the settled grasp's controls to :meth:`~mcexp.sim.scene.Scene.insertion_goal` at the
    estimate, the policy's keys (``policy``: ``n_basis``, ``duration``, ``dt``, …) as in the
    config's schema (default: its defaults, :data:`mcexp.experiment.config.PolicyConfig`)."""
    from omegaconf import OmegaConf

    from mcexp.experiment.config import PolicyConfig, policy_dmp

    keys = OmegaConf.merge(OmegaConf.structured(PolicyConfig), policy or {})
    dmp = policy_dmp(OmegaConf.create({"policy": keys}))
    scene = _mujoco_scene(params)
    u0 = scene.grasp_controls(scene.start_pose())
    goal = scene.insertion_goal(scene.nominal_pose())
    return physics_controls(dmp, np.zeros(dmp.shape), u0, goal, params.timestep)


def job_controls(job_dir: str | Path):
    """``(params, controls (n, 4), poses (B, 3))`` of a finished job folder: its test world's
    scene parameters, its policy's set points at the physics rate, and its held-out trials'
    hole poses (the estimate is the origin), as ``mcexp replay`` reads them."""
    from mcexp.experiment.config import scene_params
    from mcexp.experiment.jobfolder import hole_offsets, load_policy, read_config, read_trials

    cfg = read_config(job_dir)
    params = scene_params(cfg)
    if cfg.eval.mu is not None:
        params = params.with_(mu=cfg.eval.mu)
    dmp, theta, u0, goal = load_policy(job_dir)
    scene = _mujoco_scene(params)
    if not np.allclose(scene.grasp_controls(scene.start_pose()).ravel(), u0, atol=1e-12):
        raise ValueError(
            f"{job_dir}: the policy starts from other controls than the scene's grasp: "
            "the scene changed since the job ran"
        )
    controls = physics_controls(dmp, theta, u0, goal, params.timestep)
    return params, controls, hole_offsets(read_trials(job_dir))


def simulate_job(job_dir: str | Path, scene: DrakeScene | None = None):
    """A finished job's policy in Drake on its held-out trials: ``(scene, trajectories,
    outcome)``, judged by the job's own criteria (``scene``: a Drake scene of the job's test
    world to reuse; built when omitted)."""
    from mcexp.experiment.config import criteria
    from mcexp.experiment.jobfolder import read_config

    params, controls, poses = job_controls(job_dir)
    if scene is None:
        scene = DrakeScene(params)
    elif scene.params != params:
        raise ValueError(f"{job_dir}: the scene given is not the job's test world")
    traj = scene.rollout(np.broadcast_to(controls, (len(poses), *controls.shape)), poses)
    return scene, traj, scene.judge(traj, criteria(read_config(job_dir)))


def _mujoco_scene(params: SceneParams) -> Scene:
    return build_scene(params)


# --------------------------------------------------------------------------------------------
# What a rollout records, in the shape judge() reads.


@dataclass
class DrakeTrajectories:
    """What ``B`` Drake rollouts of ``n`` steps recorded after each step, with the names of
    :class:`mcexp.sim.rollout.Trajectories` that :func:`~mcexp.sim.success.judge` reads:
    ``time (n,)``, ``controls (B, n, 2, 2)``, ``fixture (B, 3)``, ``diverged (B,)``, ``z (B,
    n, 3)`` the object pose, ``pivots (B, n, 2, 2)`` the pad pivots, ``velocity (B, n, 3)``
    the object's, and, where recorded, ``pad_force (B, n, 2, 2)``: the force (N, world frame)
    each pad's contact exerts on the object (NaN where not recorded); ``substeps (B,)`` the
    physics steps per set point each trial ran at (1, or more where SAP failed at the
    scene's step, :meth:`DrakeScene.rollout`), ``solver_failed (B,)`` where SAP failed at
    every step tried.  Derived:
    ``contacts (B, n, 2, 2)`` the model's ``c_i(z)`` (Eq. arm2center), ``slip (B, n, 2)``,
    ``normal_force`` and ``tangential_force (B, n, 2)`` against the grasp faces' normals."""

    time: np.ndarray
    controls: np.ndarray
    fixture: np.ndarray
    diverged: np.ndarray
    z: np.ndarray
    pivots: np.ndarray
    velocity: np.ndarray
    pad_force: np.ndarray
    points: np.ndarray
    substeps: np.ndarray
    solver_failed: np.ndarray

    @cached_property
    def contacts(self) -> np.ndarray:
        return quasistatic.contact_points(self.z, self.points)

    @cached_property
    def slip(self) -> np.ndarray:
        d = self.pivots - self.contacts
        with np.errstate(invalid="ignore", over="ignore"):
            return np.hypot(d[..., 0], d[..., 1])

    @cached_property
    def _normals(self) -> np.ndarray:
        return quasistatic.contact_normals(self.z, quasistatic.dual_arm_normals())

    @cached_property
    def normal_force(self) -> np.ndarray:
        """Each pad's push into its grasp face (N): ``−f · n_i``."""
        return -np.sum(self.pad_force * self._normals, axis=-1)

    @cached_property
    def tangential_force(self) -> np.ndarray:
        n = self._normals
        t = np.stack([-n[..., 1], n[..., 0]], axis=-1)
        return np.abs(np.sum(self.pad_force * t, axis=-1))


# --------------------------------------------------------------------------------------------
# The scene.


def _batch(controls, fixture_poses) -> tuple[np.ndarray, np.ndarray]:
    """``controls`` as ``(B, n, 4)`` and ``fixture_poses`` as ``(B, 3)``, or a one-line
    ValueError naming the shape given and the ones accepted."""
    u = np.asarray(controls, dtype=float)
    if u.ndim == 2:
        u = u[None]
    if u.ndim != 3 or u.shape[-1] != 4 or u.shape[1] < 1:
        raise ValueError(
            f"controls must have shape (n_steps, 4) or (B, n_steps, 4), got {np.shape(controls)}"
        )
    b = u.shape[0]
    poses = np.asarray(fixture_poses, dtype=float)
    if poses.shape not in ((3,), (b, 3)):
        raise ValueError(f"fixture_poses must have shape (3,) or ({b}, 3), got {poses.shape}")
    return u, np.array(np.broadcast_to(poses, (b, 3)))


class DrakeScene:
    """The planar scene of ``params`` (a :class:`SceneParams` or a task name of
    :data:`~mcexp.core.params.TASKS`) in Drake, and its rollouts.

    Each fixture pose gets its own plant (the fixture is welded to the world), built on first
    use and kept; every rollout starts from the one settled grasp (:meth:`_settle`).
    """

    def __init__(self, params: SceneParams | str = "pih"):
        if isinstance(params, str):
            if params not in TASKS:
                raise ValueError(f"unknown task {params!r}; accepted: {sorted(TASKS)}")
            params = TASKS[params]
        if not isinstance(params, SceneParams):
            raise TypeError(f"params must be SceneParams or a task name, got {type(params)}")
        _pydrake()
        self.params = params
        self.scene = _mujoco_scene(params)  # the geometry's helpers and the hinge's constants
        self._built: dict[bytes, tuple] = {}
        self.last_error: str | None = None  # SAP's message, when a rollout's solve failed
        self._finer: DrakeScene | None = None
        self.u0 = self.scene.grasp_controls(self.scene.start_pose())
        self.initial_state = self._settle()

    # -- stepping ----------------------------------------------------------------------------

    def _new(self, pose):
        from pydrake.systems.analysis import Simulator

        pose = np.asarray(pose, dtype=float)
        key = pose.tobytes()
        if key not in self._built:
            from mcexp.studies.drake_plant import build_plant

            if len(self._built) >= _MAX_PLANTS:
                self._built.clear()

            self._built[key] = build_plant(self.scene, pose)
        diagram, h = self._built[key]
        simulator = Simulator(diagram)
        context = simulator.get_mutable_context()
        return simulator, context, h.plant.GetMyMutableContextFromRoot(context), h

    def _set_controls(self, h, plant_context, u) -> None:
        desired = np.concatenate([np.ravel(u), np.zeros(4)])
        h.plant.get_desired_state_input_port(h.pads_inst).FixValue(plant_context, desired)

    def _settle(self) -> np.ndarray:
        """The settled grasp's state vector: the object locked at the start pose while the
        pads, started at the contact points ``c_i``, press toward ``u0`` for ``settle_time``."""
        p = self.params
        simulator, _, pc, h = self._new(self.scene.nominal_pose())
        z0 = self.scene.start_pose()
        h.planar.set_pose(pc, z0[:2], z0[2])
        c = quasistatic.contact_points(z0, self.scene.points)
        for (jx, jy), ck in zip(h.pad_joints, c, strict=True):
            jx.set_translation(pc, ck[0])
            jy.set_translation(pc, ck[1])
        self._set_controls(h, pc, self.u0)
        h.planar.Lock(pc)
        steps = max(1, round(p.settle_time / p.timestep))
        simulator.Initialize()
        simulator.AdvanceTo(steps * p.timestep)
        h.planar.Unlock(pc)
        state = h.plant.GetPositionsAndVelocities(pc).copy()
        nq = h.plant.num_positions()
        state[nq:] = 0.0
        return state

    def rollout(
        self,
        controls,
        fixture_poses=(0.0, 0.0, 0.0),
        *,
        forces: bool = False,
        refine: int = REFINE,
    ) -> DrakeTrajectories:
        """Simulate set points ``controls`` (``(n, 4)`` or ``(B, n, 4)``, one per physics step,
        ``(u1x, u1y, u2x, u2y)``) with the fixture at ``fixture_poses`` (``(3,)`` or ``(B,
        3)``) from the settled grasp.  ``forces``: also record each pad's contact force (an
        extra contact query per step).

        A trial whose SAP solve fails (Drake's "failed to converge") is simulated again from
        its start at half the step, each set point held for two steps and the states recorded
        at this scene's steps, up to ``refine`` times (:data:`REFINE`; 0: never); the
        trajectories' ``substeps`` says which step each trial was run at and
        ``solver_failed`` where even the finest failed (the trial then counts as
        diverged)."""
        u, poses = _batch(controls, fixture_poses)
        b, n, _ = u.shape
        z, vel = np.full((b, n, 3), np.nan), np.full((b, n, 3), np.nan)
        pivots, force = np.full((b, n, 2, 2), np.nan), np.full((b, n, 2, 2), np.nan)
        diverged = np.zeros(b, dtype=bool)
        failed = np.zeros(b, dtype=bool)
        substeps = np.ones(b, dtype=int)
        dt = self.params.timestep
        settle = max(1, round(self.params.settle_time / dt))
        for i in range(b):
            diverged[i], failed[i] = self._run(
                u[i], poses[i], settle, dt, forces, z[i], vel[i], pivots[i], force[i]
            )
            if failed[i] and refine > 0:
                fine = self.finer().rollout(
                    np.repeat(u[i], 2, axis=0), poses[i], forces=forces, refine=refine - 1
                )
                z[i], vel[i], pivots[i], force[i] = (  # its states at this scene's steps
                    getattr(fine, name)[0, 1::2]
                    for name in ("z", "velocity", "pivots", "pad_force")
                )
                diverged[i], failed[i] = fine.diverged[0], fine.solver_failed[0]
                substeps[i] = 2 * fine.substeps[0]
        return DrakeTrajectories(
            time=(np.arange(n) + 1) * dt,
            controls=u.reshape(b, n, 2, 2),
            fixture=poses,
            diverged=diverged,
            z=z,
            pivots=pivots,
            velocity=vel,
            pad_force=force,
            points=self.scene.points,
            substeps=substeps,
            solver_failed=failed,
        )

    def finer(self) -> DrakeScene:
        """This scene at half the physics step (built on first use and kept): where SAP fails
        to converge, :meth:`rollout` runs the trial again here."""
        if self._finer is None:
            self._finer = DrakeScene(self.params.with_(timestep=0.5 * self.params.timestep))
        return self._finer

    def _run(self, u, pose, settle, dt, forces, z, vel, pivots, force) -> tuple[bool, bool]:
        """One trial into the arrays given: ``(diverged, SAP failed)``."""
        simulator, context, pc, h = self._new(pose)
        plant = h.plant
        plant.SetPositionsAndVelocities(pc, self.initial_state)
        context.SetTime(settle * dt)
        simulator.Initialize()
        port = plant.get_desired_state_input_port(h.pads_inst)
        desired = np.zeros(8)
        bad = not (np.abs(u) <= MAX_CONTROL).all()
        for k in range(u.shape[0]):
            desired[:4] = u[k]
            port.FixValue(pc, desired)
            try:
                simulator.AdvanceTo((settle + k + 1) * dt)
            except RuntimeError as err:  # SAP gave up: the state is lost from here on
                self.last_error = str(err)
                return True, True
            q = h.planar.get_translation(pc)
            z[k] = (*q, h.planar.get_rotation(pc))
            vel[k] = (*h.planar.get_translational_velocity(pc), h.planar.get_angular_velocity(pc))
            speed = np.abs(vel[k]).max()
            for j, (jx, jy) in enumerate(h.pad_joints):
                pivots[k, j] = jx.get_translation(pc), jy.get_translation(pc)
                rate = max(abs(jx.get_translation_rate(pc)), abs(jy.get_translation_rate(pc)))
                speed = max(speed, rate)
            if forces:
                force[k] = self._pad_forces(h, pc)
            # Diverged as MuJoCo's rollouts are: NaN, or the object or a pad pivot faster
            # than MAX_SPEED (the pads' free hinges are not watched).
            if not (np.isfinite(z[k]).all() and speed <= MAX_SPEED):
                return True, False
        return bad, False

    def _pad_forces(self, h, pc) -> np.ndarray:
        """The force (N, world ``x, y``) each pad's contact exerts on the object."""
        results = h.plant.get_contact_results_output_port().Eval(pc)
        out = np.zeros((2, 2))
        pads = {g: j for j, g in enumerate(h.pad_geoms)}
        for i in range(results.num_hydroelastic_contacts()):
            info = results.hydroelastic_contact_info(i)
            surface = info.contact_surface()
            a, b = surface.id_M(), surface.id_N()
            f = np.asarray(info.F_Ac_W().translational())[:2]  # on the body of geometry M
            if a in pads and b not in pads:
                out[pads[a]] -= f
            elif b in pads and a not in pads:
                out[pads[b]] += f
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            pair = info.point_pair()
            f = np.asarray(info.contact_force())[:2]  # on body B
            if pair.id_A in pads:
                out[pads[pair.id_A]] += f
            elif pair.id_B in pads:
                out[pads[pair.id_B]] -= f
        return out

    def judge(self, traj: DrakeTrajectories, criteria: SuccessCriteria | None = None) -> Outcome:
        """The project's own judgement (:func:`mcexp.sim.success.judge`) of Drake's states."""
        return judge(traj, self.params, SuccessCriteria() if criteria is None else criteria)

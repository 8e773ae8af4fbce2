"""A Gymnasium environment of the scene: one test trial, stepped at the policy's rate.

``import mcexp.experiment.env`` registers :data:`ENV_IDS` (``mcexp/PegInHole-v0``, the dual-arm
peg-in-hole, and ``mcexp/MultiPegInHole-v0``, its multiple peg-in-hole twin)::

    env = gymnasium.make("mcexp/PegInHole-v0", overrides=["task.chamfer_ratio=0.128"])

``overrides`` are the Hydra app's (``physics=…``, ``uncertainty.…``, ``world=proxy``, ``task.…``),
composed from the same ``conf/`` as every job, so the environment is the job's scene.

- **Episode**: each :meth:`~InsertionEnv.reset` draws the hole's (entrance) pose from the
  project's one sampler (:func:`mcexp.core.uncertainty.sample_hole_poses`, the camera's error)
  with the environment's generator, or takes it from ``options={"hole": (x, y, θ)}`` (how the
  Table I trials are replayed).  In ``world=proxy`` it also draws the trial's physics from
  the world's ranges (as ``robust_dr``'s scenarios do), or takes ``options={"physics":
  TrialPhysics}`` of one trial (``None``: the model's).  It starts from the simulator's
  settled grasp.
- **Action** ``a ∈ [−1, 1]⁴``: the motion of the two controls' set-points ``(u1x, u1y, u2x,
  u2y)`` over one policy step (``policy.dt``, 100 Hz), ``a · max_step`` metres.  With
  ``residual=True`` it is instead the set-points' offset, ``a · max_step``, from the straight
  insertion's (the Θ = 0 DMP toward the estimate) at the step's end, so ``a = 0`` is the
  straight insertion: residual learning, the usual way to start reinforcement learning from
  a working plan.  (An offset, not a motion: a motion's noise and any bias of a learning
  policy add up over the 200 steps, which wrecked every insertion of the first PPO runs.)
  Each set-point is held for the
  ``policy.dt / timestep`` physics steps of the step (the zero-order hold of
  :class:`~mcexp.experiment.objective.Objective`), after the world's latency and set-point
  noise.
- **Observation** (what the robot could know, never the true hole pose): the set-points and
  the pads' measured pivot positions, both relative to the start set-points (m), the pads'
  measured normal and tangential contact forces (N), the camera's estimate of the hole
  (``(x, y, θ)`` of the scene's nominal pose, where every trial's error is centred), and the
  fraction of the episode elapsed.
- **Reward**: minus the paper's cost (Eq. J_i) as it accrues: each step the friction,
  squeeze and stability integrands at the step's last physics state times ``policy.dt``; at
  the end also the terminal term.  The regularisation ``|Θ|²`` penalises DMP weights and
  has no counterpart for an action policy, so the return is ``−(J − α5|Θ|²)``.  A diverged
  simulation ends the episode with the reward ``−DIVERGED_COST``.
- **End**: ``terminated`` after the policy's duration (the task's horizon; time is observed)
  or on divergence; never truncated.  The last step's ``info`` holds the project's judgement
  (:func:`mcexp.sim.success.judge`): ``success``, ``reason``, ``cost``; the episode's
  :class:`~mcexp.sim.rollout.Trajectories` are :attr:`InsertionEnv.trajectories`.

Stepping: a policy step's ``policy.dt / timestep`` physics steps are one ``mujoco.rollout``
call on the episode's own ``MjData``, which carries MuJoCo's warm start (the constraint
solver's first guess, the last step's accelerations) from one call to the next, so an episode
on a DMP's controls is the batched rollout's trial and the reference ``mj_step`` loop's
(:meth:`~mcexp.sim.rollout.Simulator.rollout_reference`), step for step (a test checks both on
Table I trials).

A batch of environments (replicas of one, :meth:`InsertionEnv.replicas`) steps at once with
:func:`advance_all`, its running costs priced in one call of the batched cost
(:func:`running_costs`).  With ``carry_warm_start=False`` every policy step's physics starts
from a zero warm start instead, which MuJoCo's rollout can take per trajectory but cannot hand
back, so that the whole batch's physics is **one** ``mujoco.rollout`` call on a
:class:`Stepper`'s threads, with the states each environment gets stepped alone, whatever the
threads.  The solver converges from either start to its tolerance, so such an episode differs
from the exact one by the solver's tolerance, not in outcome: a test checks the outcomes and
the final poses against the reference loop on Table I trials.  PPO trains and is tested this
way (:mod:`mcexp.experiment.rl`).

An action outside ``[−1, 1]⁴`` or not finite is refused (``ValueError``), not clipped: a
learner's actions are clipped to the action space before they reach the environment (as
stable-baselines3 does), so one that is not is a bug to see.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import ClassVar

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from mujoco import rollout as mj_rollout
from omegaconf import DictConfig

from mcexp.core import costs, model
from mcexp.core.uncertainty import sample_hole_poses
from mcexp.core.world import sample_physics, setpoint_noise
from mcexp.experiment.config import (
    compose_config,
    cost_params,
    criteria,
    policy_dmp,
    pose_uncertainty,
    validate,
    world_ranges,
)
from mcexp.sim.rollout import MAX_CONTROL, MAX_SPEED, Simulator, Trajectories
from mcexp.sim.scene import build_scene
from mcexp.sim.success import judge

__all__ = [
    "DIVERGED_COST",
    "ENV_IDS",
    "MAX_STEP",
    "InsertionEnv",
    "Stepper",
    "advance_all",
    "compose",
    "running_costs",
]

ENV_IDS = {"pih": "mcexp/PegInHole-v0", "mmpih": "mcexp/MultiPegInHole-v0"}
"""The registered environments, by task."""

MAX_STEP = 0.01
"""Metres a set-point moves per policy step at ``|a| = 1`` (1 m/s at 100 Hz): a DMP of Table I
moves its set-points by at most a few millimetres per step, so its controls replay unclipped."""

DIVERGED_COST = 1e4
"""The cost of a diverged episode: of the order of the costliest failures of Table I's jobs
(a failed trial costs 850 to 16,000), so a diverging policy is never better off than a failing
one by much, and rewards stay on the cost's scale."""

_FULL = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
_CTRL = int(mujoco.mjtState.mjSTATE_CTRL)
_OBS_BOUND = 1e6
"""Observations are clipped to ``±_OBS_BOUND`` (m, N): far beyond a finite trial's values."""


def compose(task: str, overrides: Sequence[str] = ()) -> DictConfig:
    """The app's config of ``+task=task`` with ``overrides`` (Hydra's command-line syntax)."""
    return compose_config([f"+task={task}", *overrides])


class InsertionEnv(gym.Env):
    """One trial of a task's scene (see the module docstring).

    Args:
        task: ``pih`` or ``mmpih`` (any ``conf/task``).
        overrides: the app's overrides (``physics=…``, ``world=proxy``, ``task.chamfer_ratio=…``).
        cfg: a composed config instead of ``task`` and ``overrides``.
        residual: actions are offsets from the straight insertion's set-points.
        max_step: metres at ``|a| = 1``: per policy step, or of offset with ``residual``.
        carry_warm_start: carry MuJoCo's warm start from one policy step to the next (the
            batched rollout's trial, bit for bit); ``False``: start each policy step's physics
            from a zero warm start, so that a batch steps in one call (:func:`advance_all`).
    """

    metadata: ClassVar[dict] = {"render_modes": []}

    def __init__(
        self,
        task: str = "pih",
        overrides: Sequence[str] = (),
        *,
        cfg: DictConfig | None = None,
        residual: bool = False,
        max_step: float = MAX_STEP,
        carry_warm_start: bool = True,
    ):
        if not (np.isfinite(max_step) and max_step > 0):
            raise ValueError(f"max_step={max_step!r}: must be a positive number of metres")
        self.cfg = compose(task, overrides) if cfg is None else cfg
        params = validate(self.cfg)
        self.scene = build_scene(params)
        self.sim = Simulator(self.scene, nthread=1)
        dmp = policy_dmp(self.cfg)
        self.substeps = round(dmp.dt / params.timestep)
        self.dt = dmp.dt
        goal = self.scene.insertion_goal().ravel()
        u0 = self.sim.u0.ravel()
        self.straight = dmp.rollout(np.zeros(dmp.shape), u0, goal)  # (horizon + 1, 4)
        self.horizon = self.straight.shape[0] - 1
        self.residual, self.max_step = bool(residual), float(max_step)
        self.carry_warm_start = bool(carry_warm_start)
        self.uncertainty = pose_uncertainty(self.cfg)
        self.proxy = self.cfg.world.name == "proxy"
        self.ranges = world_ranges(self.cfg)
        self.cost = cost_params(self.cfg, params)
        self.criteria = criteria(self.cfg)
        self.estimate = self.scene.nominal_pose()
        self.action_space = spaces.Box(-1.0, 1.0, (4,), np.float32)
        self.observation_space = spaces.Box(-_OBS_BOUND, _OBS_BOUND, (16,), np.float32)
        self.trajectories: Trajectories | None = None
        self._data: mujoco.MjData | None = None
        self._stepper = mj_rollout.Rollout(nthread=0)  # on the calling thread
        lay = self.sim.layout
        self._watched = np.arange(lay.qvel.start, lay.qvel.stop)[lay.watched]
        self._u0 = self.sim.u0.ravel().copy()

    def replicas(self, n: int) -> list[InsertionEnv]:
        """``n`` environments of this one's scene: this one and ``n − 1`` copies that share
        its config, scene and simulator (nothing is compiled again) and have their own
        episodes and generators (a copy's is seeded at its first ``reset``)."""
        if n < 1:
            raise ValueError(f"n={n!r}: must be at least 1 environment")
        out = [self]
        for _ in range(n - 1):
            twin = copy.copy(self)
            twin._np_random, twin._np_random_seed = None, None
            twin._data, twin.trajectories = None, None
            twin._stepper = mj_rollout.Rollout(nthread=0)
            out.append(twin)
        return out

    # -- episode ---------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        if "hole" in options:
            hole = np.asarray(options["hole"], dtype=float)
            if hole.shape != (3,) or not np.isfinite(hole).all():
                raise ValueError(f"options['hole']={options['hole']!r}: must be (x, y, θ)")
        else:
            hole = sample_hole_poses(self.np_random, self.uncertainty, self.scene.params, 1)[0]
        if "physics" in options:  # None: the model's physics
            physics = options["physics"]
        elif self.proxy:
            physics = sample_physics(self.np_random, self.ranges, 1, self.scene.params.timestep)
        else:
            physics = None
        if physics is not None and len(physics) != 1:
            raise ValueError(f"options['physics'] has {len(physics)} trials: must be one")
        self.hole, self.physics = hole, physics
        model, state, warm = self.sim.start(hole, physics, 0)
        self._model, self._data = model, mujoco.MjData(model)
        mujoco.mj_setState(model, self._data, state, _FULL)
        self._data.qacc_warmstart[:] = warm
        self._start = state[None]
        self._models, self._datas = [model], [self._data]
        self._warm = np.empty((1, model.nv))
        first = mujoco.MjData(model)  # the start's sensors, without touching the stepped data
        mujoco.mj_setState(model, first, state, _FULL)
        first.ctrl[:] = self.sim.u0.ravel()
        mujoco.mj_forward(model, first)
        n = self.horizon * self.substeps
        nu = model.nu
        latency = 0 if physics is None else int(physics.latency[0])
        noise = 0.0 if physics is None else float(physics.noise_std)
        seeds = np.zeros(1, np.uint64) if physics is None else physics.noise_seed
        self._noise = setpoint_noise((1, n, nu), seeds, noise)[0]
        self._latency = latency
        self._planned = np.empty((n, nu))
        self._applied = np.empty((n, nu))
        self._state = np.empty((n, state.size))
        self._sensors = np.empty((n, model.nsensordata))
        self.u = self.sim.u0.ravel().copy()
        self.k = 0
        self.target = self.scene.target_pose(hole)
        self.trajectories = None
        return self._observation(state, first.sensordata), {"hole": hole.copy()}

    def step(self, action):
        diverged = self.advance(action)
        return self.conclude(diverged, running_costs([self])[0])

    def advance(self, action) -> bool:
        """The first half of :meth:`step`: set the set-points from ``action`` and simulate the
        step's physics steps; returns whether the simulation diverged.  (A batch of
        environments steps at once with :func:`advance_all` and prices its steps with
        :func:`running_costs`.)"""
        self._begin(self._action(action))
        self._simulate()
        return self._end()

    def _action(self, action) -> np.ndarray:
        """``action`` checked: the episode is running, and it is 4 finite numbers in
        ``[−1, 1]`` (one-line ``ValueError`` otherwise; nothing is stepped)."""
        if self._data is None:
            raise RuntimeError("step() before reset()")
        if self.k >= self.horizon:
            raise RuntimeError("step() after the episode ended: call reset()")
        a = np.asarray(action, dtype=float)
        if a.size != 4:
            raise ValueError(f"action of shape {a.shape}: must be 4 numbers in [-1, 1]")
        a = a.reshape(4)
        if not (np.abs(a) <= 1.0).all():  # NaN fails the comparison too
            why = "not finite" if not np.isfinite(a).all() else "outside the action space"
            raise ValueError(f"action={a.tolist()}: {why}; must be 4 numbers in [-1, 1]")
        return a

    def _begin(self, a: np.ndarray) -> None:
        """Lay out the step's set-points for the checked action ``a`` as applied (after the
        world's latency and noise)."""
        if self.residual:  # an offset from the straight insertion's set-point
            self.u = self.straight[self.k + 1] + a * self.max_step
        else:
            self.u = self.u + a * self.max_step
        j0, j1 = self.k * self.substeps, (self.k + 1) * self.substeps
        self._planned[j0:j1] = self.u
        if self._latency == 0:
            np.add(self.u, self._noise[j0:j1], out=self._applied[j0:j1])
            return
        delayed = np.arange(j0, j1) - self._latency
        held = np.where(
            (delayed >= 0)[:, None], self._planned[np.maximum(delayed, 0)], self.sim.u0.ravel()
        )
        self._applied[j0:j1] = held + self._noise[j0:j1]

    def _simulate(self) -> None:
        """The step's physics steps: one ``mujoco.rollout`` call from the last state, on the
        episode's own data, from its warm start or from zero (``carry_warm_start``)."""
        j0, j1 = self.k * self.substeps, (self.k + 1) * self.substeps
        start = self._start[0] if j0 == 0 else self._state[j0 - 1]
        if self.carry_warm_start:
            np.copyto(self._warm[0], self._data.qacc_warmstart)
        else:
            self._warm.fill(0.0)
        self._stepper.rollout(
            self._models,
            self._datas,
            start[None],
            self._applied[None, j0:j1],
            control_spec=_CTRL,
            skip_checks=True,
            nstep=self.substeps,
            initial_warmstart=self._warm,
            state=self._state[None, j0:j1],
            sensordata=self._sensors[None, j0:j1],
            chunk_size=None,
        )

    def _end(self) -> bool:
        """Whether the step diverged (a non-finite state, a watched speed or a control past the
        simulator's limits); moves the episode on by the step."""
        j0, j1 = self.k * self.substeps, (self.k + 1) * self.substeps
        block = self._state[j0:j1]
        self.k += 1
        if not np.isfinite(block).all():  # then the comparisons below see finite numbers only
            return True
        speed = np.abs(block[:, self._watched]).max()
        return not (speed <= MAX_SPEED and np.abs(self._applied[j0:j1]).max() <= MAX_CONTROL)

    def conclude(self, diverged: bool, running: float):
        """The second half of :meth:`step`: the observation, the reward (``running``, the step's
        running cost) and the end of the episode, as :meth:`step` returns them."""
        last = self.k * self.substeps - 1
        reward = -DIVERGED_COST if diverged else -running
        done = diverged or self.k == self.horizon
        info = {}
        if done:
            info = self._finish(diverged)
            if not diverged:
                reward -= info["terminal_cost"]
        obs = self._observation(self._state[last], self._sensors[last])
        return obs, float(reward), done, False, info

    def _sample(self, j: int):
        """The object pose ``(1, 1, 3)`` and the applied controls ``(1, 1, 2, 2)`` at physics
        step ``j``."""
        z = self._state[j, self.sim.layout.object]
        return z[None, None], self._applied[j].reshape(1, 1, 2, 2)

    def _terms(self, z, u) -> dict[str, np.ndarray]:
        with np.errstate(invalid="ignore", over="ignore"):
            return costs.total_cost(
                z,
                u,
                np.zeros((1, 1, 1)),
                self.target[None],
                points=self.scene.points,
                normals=self.scene.normals,
                k=self.scene.params.kc,
                dt=self.dt,
                params=self.cost,
            )

    def _finish(self, diverged: bool) -> dict:
        n = self.k * self.substeps
        traj = self.sim.record(
            self._state[None, :n],
            self._sensors[None, :n],
            self._applied[None, :n],
            self.hole[None],
            self.physics,
        )
        self.trajectories = traj
        outcome = judge(traj, self.scene.params, self.criteria)
        z, u = self._sample(n - 1)
        terminal = float(self._terms(z, u)["terminal"][0])
        return {
            "success": bool(outcome.success[0]),
            "reason": str(outcome.reason[0]),
            "diverged": bool(diverged or traj.diverged[0]),
            "terminal_cost": terminal,
            "depth_mm": float(outcome.depth[0].min() * 1e3),
            "tilt_deg": float(np.rad2deg(outcome.angle_error[0])),
        }

    def _observation(self, state: np.ndarray, sensors: np.ndarray) -> np.ndarray:
        lay, u0 = self.sim.layout, self._u0
        obs = np.empty(16)
        np.subtract(self.u, u0, out=obs[0:4])
        np.subtract(state[lay.pads].ravel(), u0, out=obs[4:8])
        force = sensors[lay.force]  # (2, 3) in each contact's frame
        np.abs(force[:, 0], out=obs[8:10])
        np.hypot(force[:, 1], force[:, 2], out=obs[10:12])
        obs[12:15] = self.estimate
        obs[15] = self.k / self.horizon
        obs[np.isnan(obs)] = 0.0
        np.clip(obs, -_OBS_BOUND, _OBS_BOUND, out=obs)
        return obs.astype(np.float32)

    def close(self):
        self.sim.close()
        super().close()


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

    def simulate(self, envs: Sequence[InsertionEnv]) -> None:
        """Fill each environment's states and sensor data of its step (after ``_begin``)."""
        first = envs[0]
        if any(e.carry_warm_start for e in envs):
            raise ValueError("Stepper: the environments carry their warm start (step them alone)")
        sizes = {_sizes(e) for e in envs}
        if len(sizes) != 1:
            raise ValueError("Stepper: the environments' models differ in size (not replicas)")
        if sizes != {self._sizes}:
            self._sizes = next(iter(sizes))
            self._datas = [mujoco.MjData(first._model) for _ in range(self.threads)]
        s, b, m = first.substeps, len(envs), first._model
        start = np.empty((b, first._start.shape[1]))
        controls = np.empty((b, s, m.nu))
        for i, e in enumerate(envs):
            j0 = e.k * s
            start[i] = e._start[0] if j0 == 0 else e._state[j0 - 1]
            controls[i] = e._applied[j0 : j0 + s]
        state = np.empty((b, s, start.shape[1]))
        sensors = np.empty((b, s, m.nsensordata))
        self._rollout.rollout(
            [e._model for e in envs],
            self._datas,
            start,
            controls,
            control_spec=_CTRL,
            skip_checks=True,
            nstep=s,
            initial_warmstart=np.zeros((b, m.nv)),
            state=state,
            sensordata=sensors,
            chunk_size=None,
        )
        for i, e in enumerate(envs):
            j0 = e.k * s
            e._state[j0 : j0 + s] = state[i]
            e._sensors[j0 : j0 + s] = sensors[i]

    def close(self) -> None:
        self._rollout.close()

    def __enter__(self) -> Stepper:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _sizes(e: InsertionEnv) -> tuple:
    if e._data is None:
        raise RuntimeError("step() before reset()")
    m = e._model
    return (e.substeps, m.nq, m.nv, m.nu, m.na, m.nsensordata, e._start.shape[1])


def advance_all(
    envs: Sequence[InsertionEnv], actions, stepper: Stepper | None = None
) -> list[bool]:
    """:meth:`InsertionEnv.advance` for every environment with its row of ``actions``: each
    one's set-points first, then their physics: in one call on ``stepper`` (environments with
    ``carry_warm_start=False``), or one environment after another (without a stepper, or for
    environments that carry their warm start).  Returns whether each diverged.  The
    environments must be distinct episodes (replicas, not one twice)."""
    if len({id(e) for e in envs}) != len(envs):
        raise ValueError("advance_all: an environment appears twice in the batch")
    actions = np.asarray(actions, dtype=float)
    if actions.shape != (len(envs), 4):
        raise ValueError(f"actions of shape {actions.shape}: must be ({len(envs)}, 4)")
    checked = [e._action(a) for e, a in zip(envs, actions, strict=True)]  # all before any step
    for e, a in zip(envs, checked, strict=True):
        e._begin(a)
    if stepper is not None and not any(e.carry_warm_start for e in envs):
        stepper.simulate(envs)
    else:
        for e in envs:
            e._simulate()
    return [e._end() for e in envs]


def running_costs(envs: Sequence[InsertionEnv]) -> np.ndarray:
    """The running cost of each environment's latest step, ``(len(envs),)``: the friction,
    squeeze and stability terms of Eq. J_i at the step's last physics state, times
    ``policy.dt`` (:func:`mcexp.core.costs.total_cost`'s integrands, priced for every
    environment in one call; a test checks an episode's sum against the whole cost).  The
    environments share one config (scene and cost)."""
    first = envs[0]
    p, scene = first.cost, first.scene
    obj = first.sim.layout.object
    rows = [e.k * e.substeps - 1 for e in envs]
    z = np.stack([e._state[j, obj] for e, j in zip(envs, rows, strict=True)])[:, None]
    u = np.stack([e._applied[j] for e, j in zip(envs, rows, strict=True)]).reshape(-1, 1, 2, 2)
    a = p.alpha
    with np.errstate(invalid="ignore", over="ignore"):
        c = model.contact_points(z, scene.points)
        n = model.contact_normals(z, scene.normals)
        friction = np.sum(costs.friction_cost(p.mu, n, u, c, p.d0), axis=(-1, -2))
        squeeze = np.sum(costs.squeeze_cost(u, c, p.l0, p.d0), axis=(-1, -2))
        hess = model.hessian_zz(z, u, scene.points, scene.params.kc)
        stability = np.sum(costs.stability_cost(hess, p.k0), axis=-1)
        total = first.dt * (a[1] * friction + a[2] * squeeze + a[3] * stability)
    return np.minimum(total, costs.COST_CAP)


for _task, _id in ENV_IDS.items():
    if _id not in gym.registry:
        gym.register(_id, entry_point=InsertionEnv, kwargs={"task": _task})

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
- **Hold** (``hold``, default 1): an action is held for ``hold`` of the policy's
  intervals, so a step of the environment spans ``hold · policy.dt`` and an episode has
  ``1/hold`` of the steps (10 Hz at ``hold=10``).  With ``residual=True`` the offset is
  held while the straight insertion's set-points go on at their own rate (one per
  ``policy.dt``), so ``a = 0`` is still the straight insertion, and an episode whose
  action is held is, physics step for physics step, the one at ``hold=1`` whose action
  repeats ``hold`` times (a test); without ``residual`` the step's motion is held.
- **Observation** (what the robot could know, never the true hole pose): the set-points and
  the pads' measured pivot positions, both relative to the start set-points (m), the pads'
  measured normal and tangential contact forces (N), the camera's estimate of the hole
  (``(x, y, θ)`` of the scene's nominal pose, where every trial's error is centred), and the
  fraction of the episode elapsed.
- **Reward**: minus the paper's cost (Eq. J_i) as it accrues: each step the friction,
  squeeze and stability integrands at the last physics state of each of its ``policy.dt``
  intervals times ``policy.dt``; at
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

A batch of environments (replicas of one, :meth:`InsertionEnv.replicas`) keeps its episodes in
the rows of shared arrays and steps at once, as a few NumPy operations on them
(:mod:`mcexp.experiment.envbatch`): :func:`advance_all`, its running costs priced in one call
of the batched cost (:func:`running_costs`), its observations and rewards made together
(:func:`conclude_all`); an environment stepped alone is a batch of one. With
``carry_warm_start=False`` every policy step's physics starts from a zero warm start instead,
which MuJoCo's rollout can take per trajectory but cannot hand back, so that the whole batch's
physics is **one** ``mujoco.rollout`` call on a :class:`Stepper`'s threads, with the states
each environment gets stepped alone, whatever the threads. The solver converges from either
start to its tolerance, so such an episode differs from the exact one by the solver's
tolerance, not in outcome: a test checks the outcomes and the final poses against the reference
loop on Table I trials. PPO trains and is tested this way (:mod:`mcexp.experiment.rl`).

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

from mcexp.core import costs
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
from mcexp.experiment.envbatch import (
    DIVERGED_COST,
    OBS_BOUND,
    Rows,
    Stepper,
    advance_all,
    conclude_all,
    observations,
    running_costs,
)
from mcexp.experiment.rlconfig import hold_check
from mcexp.sim.rollout import Simulator, Trajectories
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
    "conclude_all",
    "running_costs",
]

ENV_IDS = {"pih": "mcexp/PegInHole-v0", "mmpih": "mcexp/MultiPegInHole-v0"}
"""The registered environments, by task."""

MAX_STEP = 0.01
"""Metres a set-point moves per policy step at ``|a| = 1`` (1 m/s at 100 Hz): a DMP of Table I
moves its set-points by at most a few millimetres per step, so its controls replay unclipped."""

_FULL = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
_CTRL = int(mujoco.mjtState.mjSTATE_CTRL)


def _hold(hold, intervals: int) -> int:
    """``hold`` checked to be a whole number of ``policy.dt`` intervals dividing the policy's
    ``intervals`` (:func:`~mcexp.experiment.rlconfig.hold_check`; a one-line ``ValueError``
    naming the accepted ones otherwise)."""
    hold = int(hold) if isinstance(hold, np.integer) else hold
    ok, key, value, accepted = hold_check(hold, intervals, "hold")
    if not ok:
        raise ValueError(f"{key}={value!r}: must be {accepted}")
    return hold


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
        hold: ``policy.dt`` intervals an action is held for (a divisor of the policy's
            steps): a step of the environment spans ``hold`` of them, so the learner acts
            ``hold`` times less often (the module docstring's *Hold*).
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
        hold: int = 1,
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
        self.straight = dmp.rollout(np.zeros(dmp.shape), u0, goal)  # (intervals + 1, 4)
        self.hold = _hold(hold, self.straight.shape[0] - 1)
        self.span = self.hold * self.substeps  # physics steps a step of the environment
        self.horizon = (self.straight.shape[0] - 1) // self.hold  # steps of an episode
        self.residual, self.max_step = bool(residual), float(max_step)
        self.carry_warm_start = bool(carry_warm_start)
        self.uncertainty = pose_uncertainty(self.cfg)
        self.proxy = self.cfg.world.name == "proxy"
        self.ranges = world_ranges(self.cfg)
        self.cost = cost_params(self.cfg, params)
        self.criteria = criteria(self.cfg)
        self.estimate = self.scene.nominal_pose()
        self.action_space = spaces.Box(-1.0, 1.0, (4,), np.float32)
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (16,), np.float32)
        self.trajectories: Trajectories | None = None
        self._data: mujoco.MjData | None = None
        self._stepper = mj_rollout.Rollout(nthread=0)  # on the calling thread
        lay = self.sim.layout
        self._watched = np.arange(lay.qvel.start, lay.qvel.stop)[lay.watched]
        self._u0 = self.sim.u0.ravel().copy()
        self._rows, self._row = Rows(1), 0  # this environment's episode: row 0 of its own

    def replicas(self, n: int) -> list[InsertionEnv]:
        """``n`` environments of this one's scene: this one and ``n − 1`` copies that share
        its config, scene and simulator (nothing is compiled again) and have their own
        episodes and generators (a copy's is seeded at its first ``reset``)."""
        if n < 1:
            raise ValueError(f"n={n!r}: must be at least 1 environment")
        rows = Rows(n)  # the batch's episodes, one row each (mcexp.experiment.envbatch)
        rows.copy_row(0, self._rows, self._row)  # an episode under way goes on in row 0
        self._rows, self._row = rows, 0
        if self._data is not None:
            self._bind()
        out = [self]
        for i in range(1, n):
            twin = copy.copy(self)
            twin._np_random, twin._np_random_seed = None, None
            twin._data, twin.trajectories = None, None
            twin._stepper = mj_rollout.Rollout(nthread=0)
            twin._row = i
            out.append(twin)
        return out

    def _bind(self) -> None:
        """This environment's episode arrays: views of its row of :attr:`_rows`."""
        r, i = self._rows, self._row
        self._planned, self._applied, self._noise = r.planned[i], r.applied[i], r.noise[i]
        self._state, self._sensors = r.state[i], r.sensors[i]
        self._start, self.u = r.start[i : i + 1], r.u[i]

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
        self._models, self._datas = [model], [self._data]
        self._warm = np.empty((1, model.nv))
        first = mujoco.MjData(model)  # the start's sensors, without touching the stepped data
        mujoco.mj_setState(model, first, state, _FULL)
        first.ctrl[:] = self.sim.u0.ravel()
        mujoco.mj_forward(model, first)
        n = self.horizon * self.span
        r, i = self._rows, self._row
        r.allocate(model, n)
        self._bind()
        latency = 0 if physics is None else int(physics.latency[0])
        noise = 0.0 if physics is None else float(physics.noise_std)
        seeds = np.zeros(1, np.uint64) if physics is None else physics.noise_seed
        self._noise[:] = setpoint_noise((1, n, model.nu), seeds, noise)[0]
        r.latency[i] = latency
        r.start[i] = state
        self.u[:] = self.sim.u0.ravel()
        self.k = 0
        self.target = self.scene.target_pose(hole)
        self.trajectories = None
        obs = observations(self, self.u[None], state[None], first.sensordata[None], [0])
        return obs[0], {"hole": hole.copy()}

    def step(self, action):
        diverged = self.advance(action)
        return self.conclude(diverged, running_costs([self])[0])

    def advance(self, action) -> bool:
        """The first half of :meth:`step`: set the set-points from ``action`` (4 numbers in
        ``[−1, 1]``; one-line ``ValueError`` otherwise, and nothing is stepped) and simulate
        the step's physics steps; returns whether the simulation diverged.  (A batch of
        environments steps at once with :func:`advance_all` and prices its steps with
        :func:`running_costs`, which this is a batch of one of.)"""
        a = np.asarray(action, dtype=float)
        if a.size != 4:
            raise ValueError(f"action of shape {a.shape}: must be 4 numbers in [-1, 1]")
        return advance_all([self], a.reshape(1, 4))[0]

    def _simulate(self) -> None:
        """The step's physics steps: one ``mujoco.rollout`` call from the last state, on the
        episode's own data, from its warm start or from zero (``carry_warm_start``)."""
        j0, j1 = self.k * self.span, (self.k + 1) * self.span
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
            nstep=self.span,
            initial_warmstart=self._warm,
            state=self._state[None, j0:j1],
            sensordata=self._sensors[None, j0:j1],
            chunk_size=None,
        )

    def conclude(self, diverged: bool, running: float):
        """The second half of :meth:`step`: the observation, the reward (``running``, the step's
        running cost) and the end of the episode, as :meth:`step` returns them
        (:func:`conclude_all` of a batch of one)."""
        obs, rewards, dones, infos = conclude_all([self], [diverged], [running])
        return obs[0], float(rewards[0]), bool(dones[0]), False, infos[0]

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
        n = self.k * self.span
        traj = self.sim.record(  # copies: the rows hold the next episode after a reset
            self._state[None, :n].copy(),
            self._sensors[None, :n].copy(),
            self._applied[None, :n].copy(),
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

    def close(self):
        self.sim.close()
        super().close()


for _task, _id in ENV_IDS.items():
    if _id not in gym.registry:
        gym.register(_id, entry_point=InsertionEnv, kwargs={"task": _task})

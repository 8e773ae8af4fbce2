"""The reinforcement-learning baseline (``method=ppo``): PPO on the Gymnasium environment.

A user who does not plan would train a policy instead: stable-baselines3's PPO, the maintained
default for continuous control, learns a residual policy (its action offsets the straight
insertion's set-points, :class:`~mcexp.experiment.env.InsertionEnv` with ``residual=True``)
from the environment's observations, under the same pose distribution as the robust DMP's
scenarios (the camera's error, each episode a fresh draw) and, with
``world=proxy``, the proxy's physics (as ``robust_dr``).  Observations and rewards are
normalised by running statistics (``VecNormalize``), the usual setting for rewards of the
paper's cost scale (10 to 10⁴).

Its budget is physics steps: ``rl.budget × rl.episodes`` episodes of the policy's horizon, each
``policy.dt / timestep`` physics steps a policy step, the same per episode as a DMP rollout.
Training stops in ``rl.curve_points`` equal chunks; after each the deterministic policy runs on
the fixed validation poses (:func:`~mcexp.experiment.evaluate.validation_poses`, the poses the
DMP's curves are measured on; not counted in the budget), a point of the learning curve.  Then
it runs on the job's paired test trials (the Table I trials of its seed) and, with
``world=proxy``, on the proxy's.  The job folder is an ordinary one but for the policy: the
network's weights and the observation statistics in ``rl_policy.npz`` instead of
``policy.npz``.  An interrupted job starts afresh (stable-baselines3 keeps its own state in
pickles, which the project never writes).

The ``rl.n_envs`` environments are replicas of one scene stepped together
(:func:`~mcexp.experiment.envbatch.advance_all`: their physics in one ``mujoco.rollout``
call on the job's threads, their running costs in one call, their observations and rewards
made together by :func:`~mcexp.experiment.envbatch.conclude_all`, all of it NumPy over the
rows of the batch's shared arrays), and so are the episodes of an evaluation:
every validation or test pose's episode in lockstep, the policy acting on the batch of
observations each step.  For that, the environments start each policy step's physics from a
zero warm start (``carry_warm_start=False``): PPO's episodes, its test trials included, differ
from the exact stepping by the constraint solver's tolerance, and a test checks on Table I
trials that they end as the reference ``mj_step`` loop's do.  The straight insertion's
outcome each job records (``straight_success``) is the DMP's exact rollout, as in every job.

Needs the ``rl`` extra (``make install RL=1`` or ``pip install -e '.[rl]'``: stable-baselines3,
which brings PyTorch).
"""

from __future__ import annotations

import logging
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf

from mcexp.experiment.config import (
    ConfigError,
    policy_dmp,
    pose_uncertainty,
    threads_for_job,
    validate,
)
from mcexp.experiment.env import InsertionEnv, Stepper, advance_all, running_costs
from mcexp.experiment.envbatch import conclude_all
from mcexp.experiment.evaluate import (
    evaluate_trials,
    evaluation_metrics,
    proxy_trials,
    trial_poses,
    trial_rows,
    validation_poses,
)
from mcexp.experiment.jobfolder import read_metrics, write_rl_job
from mcexp.experiment.objective import Objective
from mcexp.experiment.provenance import git_commit, versions
from mcexp.experiment.result import Identity, Metrics, Run, Setting, Training

__all__ = [
    "Episodes",
    "SavedPolicy",
    "physics_budget",
    "ppo_model",
    "run_episodes",
    "run_rl_job",
]

log = logging.getLogger(__name__)


def _sb3():
    """stable-baselines3's pieces, or a one-line error naming the extra.

    PyTorch's optional GPU compiler, Triton, is kept from loading: its LLVM crashes the process
    (a segmentation fault on import) once dm-control has opened Mesa's EGL, whose llvmpipe
    carries another LLVM, and training on the CPU never uses it (PyTorch treats it as absent)."""
    if "triton" not in sys.modules:
        sys.modules["triton"] = None  # so that `import triton` raises ImportError
    try:
        import torch
        from stable_baselines3 import PPO
        from stable_baselines3.common.callbacks import BaseCallback
        from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize
    except ImportError:
        raise ConfigError(
            "method=ppo needs the rl extra (stable-baselines3): make install RL=1 "
            "(or pip install -e '.[rl]')"
        ) from None
    return torch, PPO, BaseCallback, DummyVecEnv, VecNormalize


def physics_budget(cfg: DictConfig, horizon: int, span: int) -> int:
    """The training's physics steps: ``rl.budget × rl.episodes`` episodes of ``horizon``
    steps of ``span`` physics steps (the environment's)."""
    return round(cfg.rl.budget * cfg.rl.episodes) * horizon * span


class Episodes:
    """Episodes of one policy on given hole poses (and physics), all stepped together: one
    replica of the environment per pose (:func:`~mcexp.experiment.env.advance_all`, on
    ``stepper`` when given), the
    policy acting on the batch of observations each step; their trajectories stacked as one
    batch, their costs and their outcomes."""

    def __init__(self, env: InsertionEnv, act, poses, physics=None, stepper=None):
        poses = np.asarray(poses, dtype=float)
        envs = _replicas(env, len(poses))
        obs = []
        for i, (e, pose) in enumerate(zip(envs, poses, strict=True)):
            options = {"hole": pose, "physics": None if physics is None else physics.take([i])}
            obs.append(e.reset(options=options)[0])
        obs, costs = np.stack(obs), np.zeros(len(envs))
        running = np.arange(len(envs))
        while running.size:
            actions = np.asarray(act(obs), dtype=float).reshape(len(envs), 4)
            batch = [envs[i] for i in running]
            diverged = advance_all(batch, actions[running], stepper)
            obs[running], rewards, dones, _ = conclude_all(batch, diverged, running_costs(batch))
            costs[running] -= rewards
            running = running[~dones]
        n = env.horizon * env.span
        states, sensors, controls = [], [], []
        for e in envs:
            t = e.trajectories
            pad = n - t.state.shape[1]  # a diverged episode ends early: hold its last state
            states.append(np.pad(t.state[0], ((0, pad), (0, 0)), mode="edge"))
            sensors.append(np.pad(t.sensordata[0], ((0, pad), (0, 0)), mode="edge"))
            controls.append(np.pad(t.controls[0].reshape(-1, 4), ((0, pad), (0, 0)), mode="edge"))
        self.trajectories = env.sim.record(
            np.stack(states), np.stack(sensors), np.stack(controls), poses, physics
        )
        self.cost = costs


def _replicas(env: InsertionEnv, n: int) -> list[InsertionEnv]:
    """``n`` replicas of ``env`` (:meth:`~mcexp.experiment.env.InsertionEnv.replicas`), kept on
    it so that every evaluation of a job reuses them."""
    kept = getattr(env, "_evaluation_replicas", None)
    if kept is None or len(kept) < n:
        kept = env.replicas(n)
        env._evaluation_replicas = kept
    return kept[:n]


def run_episodes(
    env: InsertionEnv, act, poses, physics=None, stepper: Stepper | None = None
) -> Episodes:
    """The policy ``act(obs (B, 16)) -> actions (B, 4)`` on ``poses (B, 3)`` (and
    ``physics``, B trials), every episode stepped together (in one call on ``stepper``)."""
    return Episodes(env, act, poses, physics, stepper)


def _acting(model, normalizer):
    """The trained policy's deterministic action on a raw observation."""

    def act(obs):
        action, _ = model.predict(normalizer.normalize_obs(obs), deterministic=True)
        return action

    return act


def _make_env(cfg: DictConfig) -> InsertionEnv:
    """The job's environment, stepped in batches (a zero warm start each policy step)."""
    r = cfg.rl
    return InsertionEnv(
        cfg=cfg, residual=r.residual, max_step=r.max_step, carry_warm_start=False, hold=r.hold
    )


class _Batched:
    """The methods of :func:`_batched`'s vector environment (a mixin before ``VecEnv``)."""

    def __init__(self, envs: list[InsertionEnv], stepper: Stepper | None = None):
        self.envs, self.stepper = envs, stepper
        super().__init__(len(envs), envs[0].observation_space, envs[0].action_space)
        self._actions = None

    def reset(self):
        obs = []
        for i, env in enumerate(self.envs):
            options = {"options": self._options[i]} if self._options[i] else {}
            o, self.reset_infos[i] = env.reset(seed=self._seeds[i], **options)
            obs.append(o)
        self._reset_seeds()
        self._reset_options()
        return np.stack(obs)

    def step_async(self, actions):
        self._actions = actions

    def step_wait(self):
        diverged = advance_all(self.envs, self._actions, self.stepper)
        obs, rewards, dones, infos = conclude_all(self.envs, diverged, running_costs(self.envs))
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = obs[i].copy()
            infos[i]["TimeLimit.truncated"] = False
            obs[i], self.reset_infos[i] = self.envs[i].reset()
        return obs, rewards.astype(np.float32), dones, infos

    def close(self):  # the stepper is its owner's (run_rl_job's) to close
        for env in self.envs:
            env.close()

    def _chosen(self, indices):
        return [self.envs[i] for i in self._get_indices(indices)]

    def get_attr(self, attr_name, indices=None):
        return [getattr(env, attr_name) for env in self._chosen(indices)]

    def set_attr(self, attr_name, value, indices=None):
        for env in self._chosen(indices):
            setattr(env, attr_name, value)

    def env_method(self, method_name, *args, indices=None, **kwargs):
        return [getattr(env, method_name)(*args, **kwargs) for env in self._chosen(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False for _ in self._chosen(indices)]


def _batched(VecEnv):
    """A stable-baselines3 vector environment class of :class:`InsertionEnv` environments
    that prices every step of the batch in one call (:func:`~mcexp.experiment.env.
    running_costs`: the cost is most of a step's time) and otherwise behaves as
    ``DummyVecEnv`` (seeds ``seed + i``, an ended episode resets at once, its last
    observation in ``terminal_observation``)."""
    return type("BatchedEnv", (_Batched, VecEnv), {})


def _counter(base):
    class Counter(base):
        """Episodes finished and diverged, and the costs of the latest ones."""

        def __init__(self):
            super().__init__()
            self.episodes, self.diverged, self.costs = 0, 0, []

        def _on_step(self) -> bool:
            for done, info in zip(self.locals["dones"], self.locals["infos"], strict=True):
                if done:
                    self.episodes += 1
                    self.diverged += bool(info.get("diverged"))
                    if "episode" in info:
                        self.costs.append(-float(info["episode"]["r"]))
            return True

    return Counter()


def ppo_model(cfg: DictConfig, stepper: Stepper | None = None):
    """The job's PPO learner on its vector environment (``rl.n_envs`` replicas, their physics
    in one call on ``stepper``, observations and rewards normalised): ``(model, normalizer)``."""
    torch, PPO, _, _, VecNormalize = _sb3()
    # One thread for the 64 × 64 network: a second one only contends with the environments'
    # physics threads (``threads``) on a small machine (rounds of PPO learning 8× slower in
    # mcexp bench --ppo on a 2-core VM, where one thread kept every round alike).
    torch.set_num_threads(1)
    from stable_baselines3.common.vec_env import VecEnv, VecMonitor

    r = cfg.rl
    venv = VecMonitor(_batched(VecEnv)(_make_env(cfg).replicas(r.n_envs), stepper))
    normalizer = VecNormalize(venv, gamma=r.gamma)
    model = PPO(
        "MlpPolicy",
        normalizer,
        n_steps=r.n_steps,
        batch_size=r.batch_size,
        n_epochs=r.n_epochs,
        learning_rate=r.learning_rate,
        gamma=r.gamma,
        gae_lambda=r.gae_lambda,
        clip_range=r.clip_range,
        ent_coef=r.ent_coef,
        policy_kwargs={"log_std_init": r.log_std_init, "net_arch": [r.hidden, r.hidden]},
        seed=cfg.seed,
        device="cpu",
        verbose=0,
    )
    # A logger that writes nothing: without one, every learn() call has stable-baselines3
    # configure its own, which makes an empty SB3-<time> folder in the system's temporary
    # folder (SB3_LOGDIR where set) per job.  What it records never reaches the training.
    from stable_baselines3.common.logger import Logger

    model.set_logger(Logger(None, []))
    return model, normalizer


def _train(cfg: DictConfig, stepper: Stepper | None = None):
    """Train PPO on the job's budget, the environments' physics on ``stepper``;
    returns the model, its normaliser, the curve, the episode counter and the validation
    environment."""
    _, _, BaseCallback, _, _ = _sb3()
    r = cfg.rl
    model, normalizer = ppo_model(cfg, stepper)
    env = _make_env(cfg)
    poses = validation_poses(cfg.seed, pose_uncertainty(cfg), env.scene.params)
    steps = physics_budget(cfg, env.horizon, env.span) // env.span
    counter, curve, done = _counter(BaseCallback), [], 0
    for point in range(1, r.curve_points + 1):
        chunk = steps * point // r.curve_points - done
        if chunk > 0:
            model.learn(total_timesteps=chunk, reset_num_timesteps=False, callback=counter)
        done = model.num_timesteps
        normalizer.training = False
        validation = run_episodes(env, _acting(model, normalizer), poses, stepper=stepper)
        normalizer.training = True
        judged = trial_rows(
            validation.trajectories, validation.cost, poses, env.scene, env.criteria
        )
        recent = counter.costs[-100:]
        curve.append(
            {
                "update": int(model._n_updates // r.n_epochs),
                "episodes": counter.episodes,
                "physics_steps": int(model.num_timesteps * env.span),
                "simulated": counter.episodes,
                "mean_total": float(np.mean(recent)) if recent else None,
                "validation_success": float(np.mean([row["success"] for row in judged])),
                "diverged": counter.diverged,
            }
        )
        log.info("ppo: %s", curve[-1])
    normalizer.training = False
    return model, normalizer, curve, counter, env


def _tested(
    cfg: DictConfig, env: InsertionEnv, act, stepper: Stepper | None = None
) -> tuple[list[dict], list[dict] | None]:
    """The policy on the job's paired test trials (with the straight insertion's outcome on
    each, as every job records) and, with ``world=proxy``, on the proxy's trials."""
    params = env.scene.params
    poses = trial_poses([cfg.eval.seed, cfg.seed], pose_uncertainty(cfg), params, cfg.eval.trials)
    episodes = run_episodes(env, act, poses, stepper=stepper)
    rows = trial_rows(episodes.trajectories, episodes.cost, poses, env.scene, env.criteria)
    goal = env.scene.insertion_goal().ravel()
    dmp = policy_dmp(cfg)
    straight = evaluate_trials(
        Objective(env.sim, dmp, poses, goal), np.zeros(dmp.shape), env.criteria
    )[0]
    for row, s in zip(rows, straight, strict=True):
        row["straight_success"] = s["success"]
    if not env.proxy:
        return rows, None
    proxy_poses, physics, _ = proxy_trials(cfg, params, params.timestep)
    episodes = run_episodes(env, act, proxy_poses, physics, stepper=stepper)
    proxy_rows = trial_rows(
        episodes.trajectories, episodes.cost, proxy_poses, env.scene, env.criteria
    )
    columns = physics.as_columns()
    for i, row in enumerate(proxy_rows):
        row.update({k: v[i].item() for k, v in columns.items()})
    return rows, proxy_rows


def _metrics(cfg, curve, counter, rows, proxy_rows, info) -> Metrics:
    tested = len(rows) + (len(proxy_rows) if proxy_rows else 0)
    costs = [row["mean_total"] for row in curve if row["mean_total"] is not None]
    start, final = (costs[0], costs[-1]) if costs else (None, None)
    return Metrics(
        identity=Identity(
            study=cfg.study,
            task=cfg.task.name,
            method="ppo",
            optimizer="ppo",
            world=str(cfg.world.name),
            frame=str(cfg.uncertainty.frame),
            seed=cfg.seed,
            eval_seed=cfg.eval.seed,
        ),
        setting=Setting(
            chamfer_ratio=cfg.task.chamfer_ratio,
            mu=cfg.task.mu,
            mu_hole=cfg.task.mu_hole,
            eval_mu=cfg.task.mu if cfg.eval.mu is None else cfg.eval.mu,
            scenarios=None,
            exploration_mm=float(cfg.rl.max_step * np.exp(cfg.rl.log_std_init) * 1e3),
            elitist=None,
        ),
        evaluation=evaluation_metrics(rows, proxy_rows),
        training=Training(
            final_cost={"total": float(np.mean([r["cost"] for r in rows]))},
            start_cost=start,
            best_cost=None,
            mean_final_cost=final,
            improvement=float((start - final) / start) if start else None,
            flat_curve=False,
            updates=int(curve[-1]["update"]),
            converged=False,
            rollouts_simulated=int(counter.episodes + tested),
            diverged_rollouts=int(counter.diverged),
        ),
        run=Run(
            **info, finished_at=time.time(), versions=versions(_PACKAGES), git_commit=git_commit()
        ),
    )


_PACKAGES = ("mcexp", "mujoco", "numpy", "gymnasium", "stable-baselines3", "torch")


def _weights(model, normalizer) -> dict[str, np.ndarray]:
    """The policy network's tensors and the observation statistics, as arrays."""
    arrays = {f"policy/{k}": v.detach().cpu().numpy() for k, v in model.policy.state_dict().items()}
    rms = normalizer.obs_rms
    arrays.update(
        obs_mean=np.asarray(rms.mean),
        obs_var=np.asarray(rms.var),
        obs_count=np.asarray(rms.count),
        clip_obs=np.asarray(normalizer.clip_obs),
        obs_epsilon=np.asarray(normalizer.epsilon),
    )
    return arrays


class SavedPolicy:
    """A trained policy from its ``rl_policy.npz``, in NumPy: the observation normaliser
    (``VecNormalize``'s ``clip((o − mean) / √(var + ε), ±clip_obs)``) and the actor
    (``tanh`` layers, then the action head's mean, clipped to the action space), the action
    stable-baselines3's deterministic ``predict`` returns.  Replays a job without
    stable-baselines3."""

    def __init__(self, arrays: dict[str, np.ndarray]):
        self.mean, self.var = arrays["obs_mean"], arrays["obs_var"]
        self.clip, self.eps = float(arrays["clip_obs"]), float(arrays["obs_epsilon"])
        prefix = "policy/mlp_extractor.policy_net."
        index = sorted(
            {int(k[len(prefix) :].split(".")[0]) for k in arrays if k.startswith(prefix)}
        )
        self.layers = [(arrays[f"{prefix}{i}.weight"], arrays[f"{prefix}{i}.bias"]) for i in index]
        self.head = (arrays["policy/action_net.weight"], arrays["policy/action_net.bias"])

    def normalised(self, obs) -> np.ndarray:
        """The observations as the network reads them: normalised, clipped, in float32."""
        obs = np.asarray(obs, dtype=float)
        x = np.clip((obs - self.mean) / np.sqrt(self.var + self.eps), -self.clip, self.clip)
        return x.astype(np.float32)  # the network's own precision

    def mean_action(self, obs) -> np.ndarray:
        """The action head's mean before the clip to the action space (where
        stable-baselines3 adds an exploring policy's noise)."""
        x = self.normalised(obs)
        for w, b in self.layers:
            x = np.tanh(x @ w.T + b)
        return x @ self.head[0].T + self.head[1]

    def __call__(self, obs) -> np.ndarray:
        return np.clip(self.mean_action(obs), -1.0, 1.0)


def run_rl_job(cfg: DictConfig, out: str | Path, digest: str, *, parallel_jobs: int = 1) -> Metrics:
    """Train and test ``method=ppo`` into ``out`` (see the module docstring); a finished job
    with the same config ``digest`` is skipped."""
    out = Path(out)
    validate(cfg)
    try:
        done = read_metrics(out)
        if done.run.config_digest == digest:
            log.info("%s is complete: skipped", out)
            return done
    except (OSError, ValueError, KeyError, TypeError):
        pass
    _sb3()
    started = time.perf_counter()
    threads = threads_for_job(cfg, parallel_jobs)
    resolved = OmegaConf.to_container(cfg, resolve=True)
    resolved.pop("hydra", None)
    with Stepper(threads) as stepper:  # the environments' physics
        model, normalizer, curve, counter, env = _train(cfg, stepper)
        rows, proxy_rows = _tested(cfg, env, _acting(model, normalizer), stepper)
    info = {"threads": threads, "wall_s": time.perf_counter() - started, "config_digest": digest}
    metrics = _metrics(cfg, curve, counter, rows, proxy_rows, info)
    write_rl_job(
        out,
        config=resolved,
        weights=_weights(model, normalizer),
        curve=pd.DataFrame(curve),
        trials=pd.DataFrame(rows),
        proxy_trials=None if proxy_rows is None else pd.DataFrame(proxy_rows),
        metrics=metrics,
    )
    log.info("%s: %d/%d successes", out, metrics.evaluation.success, metrics.evaluation.trials)
    return metrics

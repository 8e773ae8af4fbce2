"""The Gymnasium environment against the batched rollout, the paper's cost and the sampler."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from mcexp.core.dmp import DMP
from mcexp.core.uncertainty import sample_hole_poses
from mcexp.experiment import env as envmod
from mcexp.experiment.config import policy_dmp, pose_uncertainty
from mcexp.experiment.evaluate import evaluate_trials, proxy_trials, trial_poses
from mcexp.experiment.objective import Objective, trajectory_costs
from mcexp.sim.success import judge

ROW = ["task.chamfer_ratio=0.385"]


@pytest.fixture(scope="module")
def env():
    e = envmod.InsertionEnv("pih", ROW)
    yield e
    e.close()


def _dmp_actions(e: envmod.InsertionEnv, dmp: DMP, theta) -> np.ndarray:
    """The actions that move the set-points along the DMP's samples ``u(t_1) … u(T)``."""
    u = dmp.rollout(theta, e.sim.u0.ravel(), e.scene.insertion_goal().ravel())
    return np.diff(u, axis=0) / e.max_step


def _episode(e, actions, **options):
    obs, _ = e.reset(options=options or None)
    observations, rewards, info = [obs], [], {}
    for a in actions:
        obs, r, terminated, truncated, info = e.step(a)
        observations.append(obs)
        rewards.append(r)
        assert not truncated
        if terminated:
            break
    return np.array(observations), np.array(rewards), info


@pytest.mark.parametrize("task", ["pih", "mmpih"])
def test_registered_envs_pass_the_checker(task):
    e = gym.make(envmod.ENV_IDS[task], overrides=ROW if task == "pih" else [])
    assert e.unwrapped.cfg.task.name == task
    check_env(e.unwrapped, skip_render_check=True)
    e.close()


def test_overrides_compose_the_apps_groups():
    e = gym.make(envmod.ENV_IDS["mmpih"], overrides=["task.chamfer_ratio=0.128", "world=proxy"])
    u = e.unwrapped
    assert u.scene.params.chamfer_ratio == 0.128 and u.scene.params.n_pegs == 2 and u.proxy
    e.close()


def test_reset_draws_the_hole_from_the_projects_sampler(env):
    _, info = env.reset(seed=11)
    expected = sample_hole_poses(
        np.random.default_rng(11), pose_uncertainty(env.cfg), env.scene.params, 1
    )[0]
    np.testing.assert_array_equal(info["hole"], expected)


def test_the_observation_does_not_see_the_true_pose(env):
    first, _ = env.reset(options={"hole": np.zeros(3)})
    second, _ = env.reset(options={"hole": np.array([0.02, 0.0, 0.05])})
    np.testing.assert_array_equal(first, second)  # same start, and only the estimate is seen
    assert env.observation_space.contains(first)


def test_episodes_are_deterministic_under_a_seed(env):
    actions = np.random.default_rng(3).uniform(-0.3, 0.3, (env.horizon, 4))
    runs = []
    for _ in range(2):
        env.reset(seed=5)
        runs.append([env.step(a)[:2] for a in actions])
    for (o1, r1), (o2, r2) in zip(*runs, strict=True):
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2


def test_table1_trials_replay_with_the_batched_rollouts_outcomes(env):
    """20 trials of Table I's seed 0 (eval seed 2024), a DMP with some weights: every
    trajectory is the batched rollout's, step for step, and so is every outcome."""
    dmp = policy_dmp(env.cfg)
    theta = np.random.default_rng(0).normal(0.0, 0.02, dmp.shape)
    poses = trial_poses([2024, 0], pose_uncertainty(env.cfg), env.scene.params, 20)
    goal = env.scene.insertion_goal().ravel()
    objective = Objective(env.sim, dmp, poses, goal)
    rows, traj = evaluate_trials(objective, theta)
    actions = _dmp_actions(env, dmp, theta)
    assert np.abs(actions).max() < 1  # the DMP's motion is inside the action space
    outcomes = []
    for i, pose in enumerate(poses):
        _, _, info = _episode(env, actions, hole=pose)
        np.testing.assert_array_equal(env.trajectories.state[0], traj.state[i])
        outcomes.append(info["success"])
        assert info["reason"] == rows[i]["reason"]
    assert outcomes == [r["success"] for r in rows]
    assert 0 < sum(outcomes) < 20  # both outcomes occur, so the comparison can tell


def test_the_return_is_minus_the_papers_cost_without_regularisation(env):
    dmp = policy_dmp(env.cfg)
    theta = np.random.default_rng(1).normal(0.0, 0.02, dmp.shape)
    pose = np.array([0.004, 0.0, np.deg2rad(2.0)])
    _, rewards, info = _episode(env, _dmp_actions(env, dmp, theta), hole=pose)
    goal = env.scene.insertion_goal().ravel()
    objective = Objective(env.sim, dmp, pose[None], goal, params=env.cost)
    assert env.cost.terminal_space == "tip"  # the config's default cost=tip
    traj = objective.simulate(theta[None])
    parts = trajectory_costs(
        traj, theta[None], objective.targets, env.sim, objective.params, every=env.substeps
    )
    expected = parts["total"][0] - parts["regularisation"][0]
    assert rewards.sum() == pytest.approx(-expected, rel=1e-9)
    assert info["terminal_cost"] == pytest.approx(parts["terminal"][0], rel=1e-12)
    assert info["success"] == bool(judge(traj, env.scene.params).success[0])


def test_residual_zero_actions_are_the_straight_insertion():
    e = envmod.InsertionEnv("pih", ROW, residual=True)
    dmp = policy_dmp(e.cfg)
    pose = np.array([0.003, 0.0, 0.01])
    _episode(e, np.zeros((e.horizon, 4)), hole=pose)
    objective = Objective(e.sim, dmp, pose[None], e.scene.insertion_goal().ravel())
    straight = objective.simulate(np.zeros((1, *dmp.shape)))
    np.testing.assert_allclose(e.trajectories.z[0], straight.z[0], atol=1e-9)
    e.close()


def test_proxy_trials_replay_with_their_latency_noise_and_physics():
    e = envmod.InsertionEnv("pih", [*ROW, "world=proxy", "eval.trials=3"])
    params = e.scene.params
    poses, physics, _ = proxy_trials(e.cfg, params, params.timestep)
    assert physics.latency.any() and physics.noise_std > 0  # the proxy's own effects are on
    dmp = policy_dmp(e.cfg)
    theta = np.zeros(dmp.shape)
    objective = Objective(e.sim, dmp, poses, e.scene.insertion_goal().ravel(), physics=physics)
    traj = objective.simulate(theta[None])
    for i, pose in enumerate(poses):
        _episode(e, _dmp_actions(e, dmp, theta), hole=pose, physics=physics.take([i]))
        np.testing.assert_allclose(e.trajectories.state[0], traj.state[i], rtol=0, atol=1e-12)
    e.close()


def test_proxy_episodes_draw_their_physics(env):
    e = envmod.InsertionEnv("pih", [*ROW, "world=proxy"])
    e.reset(seed=1)
    assert e.physics is not None and len(e.physics) == 1
    env.reset(seed=1)
    assert env.physics is None  # the model's world
    e.close()


def test_bad_use_gives_one_line_errors(env):
    with pytest.raises(ValueError, match=r"options\['hole'\].*\(x, y, θ\)"):
        env.reset(options={"hole": [0.0, 0.0]})
    with pytest.raises(ValueError, match=r"max_step=0.*positive"):
        envmod.InsertionEnv("pih", ROW, max_step=0.0)
    fresh = envmod.InsertionEnv("pih", ROW)
    with pytest.raises(RuntimeError, match=r"before reset"):
        fresh.step(np.zeros(4))
    fresh.close()
    env.reset(seed=0)
    for _ in range(env.horizon):
        env.step(np.zeros(4))
    with pytest.raises(RuntimeError, match="after the episode ended"):
        env.step(np.zeros(4))


@pytest.mark.parametrize(
    ("action", "why"),
    [
        ([np.nan, 0.0, 0.0, 0.0], "not finite"),
        ([0.0, np.inf, 0.0, 0.0], "not finite"),
        ([0.0, 0.0, 1.5, 0.0], "outside the action space"),
        ([0.0, 0.0, 0.0, -1.0001], "outside the action space"),
        ([0.0, 0.0, 0.0], r"shape \(3,\)"),
    ],
)
def test_a_bad_action_is_refused_and_nothing_is_stepped(env, action, why):
    env.reset(seed=2)
    env.step(np.zeros(4))
    u, k, state = env.u.copy(), env.k, env._state[: env.k * env.substeps].copy()
    with pytest.raises(ValueError, match=why) as err:
        env.step(np.array(action))
    assert "\n" not in str(err.value) and "[-1, 1]" in str(err.value)
    assert env.k == k and np.array_equal(env.u, u)
    np.testing.assert_array_equal(env._state[: k * env.substeps], state)
    env.step(np.ones(4))  # the bounds themselves are inside the action space
    np.testing.assert_allclose(env.u - u, np.full(4, env.max_step))


def test_episodes_are_the_reference_mj_step_loops_on_table1_trials(env):
    """The environment's stepping (one ``mujoco.rollout`` call a policy step) against the
    simulator's slow reference path (``mj_step`` in Python), on Table I trials of seed 1 (the
    straight insertion's): the
    same states, bit for bit, so the same outcomes."""
    dmp = policy_dmp(env.cfg)
    theta = np.zeros(dmp.shape)  # the straight insertion: Table I's base row
    poses = trial_poses([2024, 1], pose_uncertainty(env.cfg), env.scene.params, 8)
    goal = env.scene.insertion_goal().ravel()
    controls = Objective(env.sim, dmp, poses, goal).controls(theta[None])[0]
    reference = env.sim.rollout_reference(np.broadcast_to(controls, (8, *controls.shape)), poses)
    expected = judge(reference, env.scene.params)
    actions = _dmp_actions(env, dmp, theta)
    for i, pose in enumerate(poses):
        _, _, info = _episode(env, actions, hole=pose)
        np.testing.assert_array_equal(env.trajectories.state[0], reference.state[i])
        assert info["success"] == bool(expected.success[i])
    assert 0 < expected.success.sum() < 8  # both outcomes occur, so the comparison can tell


def _alone(e, poses, actions) -> list[np.ndarray]:
    """Each pose's states after ``actions[i]``, ``e`` stepped alone."""
    out = []
    for pose, acts in zip(poses, actions, strict=True):
        e.reset(options={"hole": pose})
        for a in acts:
            e.step(a)
        out.append(e._state[: len(acts) * e.substeps].copy())
    return out


def test_a_batch_steps_as_its_environments_alone_on_threads_or_not(env):
    """:func:`advance_all` over replicas gives every environment the states it has stepped
    alone: one after another for environments that carry their warm start (a stepper given or
    not), and in one call on a :class:`Stepper` of one or two threads for those that start
    each step from zero."""
    actions = np.random.default_rng(7).uniform(-0.5, 0.5, (3, 12, 4))
    poses = [np.array([0.002 * i, 0.0, 0.01 * i]) for i in range(3)]
    zero = envmod.InsertionEnv("pih", ROW, carry_warm_start=False)
    for e, steppers in (
        (env, (None, envmod.Stepper(2))),
        (zero, (None, *map(envmod.Stepper, (1, 2)))),
    ):
        batch = e.replicas(3)
        assert batch[0] is e and batch[1].scene is e.scene and batch[1].sim is e.sim
        alone = _alone(e, poses, actions)
        for stepper in steppers:
            for twin, pose in zip(batch, poses, strict=True):
                twin.reset(options={"hole": pose})
            for t in range(12):
                assert envmod.advance_all(batch, actions[:, t], stepper) == [False] * 3
            for twin, expected in zip(batch, alone, strict=True):
                np.testing.assert_array_equal(twin._state[: 12 * twin.substeps], expected)
    # the zero start is a different (and equally converged) stepping from the carried one
    assert not np.array_equal(alone[0], _alone(env, poses[:1], actions[:1])[0])
    with pytest.raises(ValueError, match="carry their warm start"):
        envmod.Stepper(1).simulate(env.replicas(2))
    with pytest.raises(ValueError, match="appears twice"):
        envmod.advance_all([env, env], np.zeros((2, 4)))
    with pytest.raises(ValueError, match=r"must be \(3, 4\)"):
        envmod.advance_all(batch, np.zeros((2, 4)))
    with pytest.raises(ValueError, match="threads=0: must be at least 1"):
        envmod.Stepper(0)
    zero.close()


def test_zero_warm_start_episodes_end_as_the_reference_loops_on_table1_trials(env):
    """Episodes stepped in one call a policy step from a zero warm start (how PPO trains and
    is tested) against the reference ``mj_step`` loop (the warm start carried through): on 20
    Table I trials of seed 0 under a DMP with some weights and 8 of seed 1 under the straight
    insertion, every outcome and reason is the same, and the object ends within 0.5 mm and
    0.05° of the reference's pose."""
    from mcexp.experiment.rl import run_episodes

    e = envmod.InsertionEnv("pih", ROW, carry_warm_start=False)
    dmp = policy_dmp(e.cfg)
    goal = e.scene.insertion_goal().ravel()
    rng = np.random.default_rng(0)
    cases = [
        ([2024, 0], 20, rng.normal(0.0, 0.02, dmp.shape)),
        ([2024, 1], 8, np.zeros(dmp.shape)),
    ]
    outcomes = []
    with envmod.Stepper(2) as stepper:
        for entropy, n, theta in cases:
            poses = trial_poses(entropy, pose_uncertainty(e.cfg), e.scene.params, n)
            controls = Objective(e.sim, dmp, poses, goal).controls(theta[None])[0]
            reference = e.sim.rollout_reference(
                np.broadcast_to(controls, (n, *controls.shape)), poses
            )
            expected = judge(reference, e.scene.params)
            actions = _dmp_actions(e, dmp, theta)

            def act(obs, actions=actions):
                k = round(float(obs[0, 15]) * e.horizon)  # every episode is at step k
                return np.broadcast_to(actions[k], (len(obs), 4))

            got = run_episodes(e, act, poses, stepper=stepper).trajectories
            judged = judge(got, e.scene.params)
            np.testing.assert_array_equal(judged.success, expected.success)
            np.testing.assert_array_equal(judged.reason, expected.reason)
            gap = np.abs(got.z[:, -1] - reference.z[:, -1])
            assert gap[:, :2].max() < 5e-4 and np.rad2deg(gap[:, 2].max()) < 0.05
            assert not np.array_equal(got.state, reference.state)  # not the same bits
            outcomes.extend(expected.success)
    assert 0 < sum(outcomes) < len(outcomes)  # both outcomes occur, so the comparison can tell
    e.close()


def _held_episode(e, act, hole, physics):
    """An episode of ``act`` on ``e``: its actions, rewards and last ``info``."""
    obs, _ = e.reset(options={"hole": hole, "physics": physics})
    actions, rewards, done, info = [], [], False, {}
    while not done:
        actions.append(act(obs[None])[0])
        obs, reward, done, _, info = e.step(actions[-1])
        rewards.append(reward)
    return np.array(actions), np.array(rewards), info


@pytest.mark.parametrize("residual", [True, False])
def test_a_held_action_is_the_action_repeated_without_hold(residual):
    """``hold=5`` against ``hold=1`` in the proxy world (latency, set-point noise, physics):
    a held offset is the same offset repeated 5 times, a held motion the motion followed by
    4 standing steps; the same states to the last bit, each held step's reward the sum of its
    5 steps' rewards, the same judgement."""
    overrides = [*ROW, "world=proxy", "eval.trials=2"]
    held = envmod.InsertionEnv("pih", overrides, residual=residual, hold=5)
    plain = envmod.InsertionEnv("pih", overrides, residual=residual)
    assert (held.horizon, held.span) == (plain.horizon // 5, plain.substeps * 5)
    params = held.scene.params
    poses, physics, _ = proxy_trials(held.cfg, params, params.timestep)
    assert physics.latency.any() and physics.noise_std > 0
    gain = np.array([8.0])
    for i, pose in enumerate(poses):
        actions, rewards, info = _held_episode(
            held, lambda obs: _feedback(obs, gain), pose, physics.take([i])
        )
        assert len(actions) == held.horizon
        if residual:
            repeated = np.repeat(actions, 5, axis=0)
        else:
            repeated = np.zeros((plain.horizon, 4))
            repeated[::5] = actions
        steps = iter(repeated)
        _, plain_rewards, plain_info = _held_episode(
            plain, lambda obs, steps=steps: next(steps)[None], pose, physics.take([i])
        )
        np.testing.assert_array_equal(held.trajectories.state, plain.trajectories.state)
        np.testing.assert_allclose(rewards, plain_rewards.reshape(-1, 5).sum(axis=1), rtol=1e-12)
        assert info == plain_info
    held.close()
    plain.close()


@pytest.mark.parametrize("hold", [0, 3, 2.0, 400])
def test_a_hold_that_does_not_divide_the_policys_steps_is_refused(hold):
    with pytest.raises(ValueError, match=rf"hold={hold}: must be a divisor of the policy's 200 "):
        envmod.InsertionEnv("pih", ROW, hold=hold)


@pytest.mark.parametrize("hold", [1, 4])
def test_episodes_stepped_together_are_the_episodes_stepped_alone(hold):
    """:func:`mcexp.experiment.rl.run_episodes` (every pose's episode in lockstep, the policy
    acting on the batch) against the same policy's episodes one at a time."""
    from mcexp.experiment.rl import run_episodes

    e = envmod.InsertionEnv("pih", ROW, residual=True, carry_warm_start=False, hold=hold)
    poses = trial_poses([2024, 0], pose_uncertainty(e.cfg), e.scene.params, 3)

    def act(obs):  # a feedback policy: the action depends on what is observed
        return np.clip(np.tanh(np.atleast_2d(obs)[:, 4:8] * 30.0), -1, 1) * 0.2

    with envmod.Stepper(2) as stepper:
        together = run_episodes(e, act, poses, stepper=stepper)
    for i, pose in enumerate(poses):
        obs, _ = e.reset(options={"hole": pose})
        total, done = 0.0, False
        while not done:
            obs, reward, done, _, _ = e.step(act(obs)[0])
            total -= reward
        np.testing.assert_array_equal(together.trajectories.state[i], e.trajectories.state[0])
        assert together.cost[i] == pytest.approx(total, rel=1e-12)
    e.close()


def _feedback(obs, gains):
    """Actions of a feedback policy on observations ``(B, 16)``, one gain per episode."""
    return np.clip(np.tanh(obs[:, 4:8] * gains[:, None]), -1, 1) * 0.3


def test_a_proxy_batch_with_episodes_ending_early_steps_as_each_episode_alone(monkeypatch):
    """Lockstep episodes in the proxy world (each trial's latency, set-point noise and physics)
    where some end early, judged diverged at different steps (a watched speed limit lowered
    to 0.5 m/s, which the policy's own motion crosses), against each episode stepped alone:
    the same states step for step, the same costs to the last bit, the same ends."""
    from mcexp.experiment import envbatch
    from mcexp.experiment.rl import run_episodes

    monkeypatch.setattr(envbatch, "MAX_SPEED", 0.5)
    e = envmod.InsertionEnv("pih", [*ROW, "world=proxy", "eval.trials=4"], carry_warm_start=False)
    params = e.scene.params
    poses, physics, _ = proxy_trials(e.cfg, params, params.timestep)
    assert physics.latency.any() and physics.noise_std > 0
    gains = np.array([0.5, 2.0, 8.0, 30.0])  # one per episode: a faster motion ends sooner
    with envmod.Stepper(2) as stepper:
        together = run_episodes(e, lambda obs: _feedback(obs, gains), poses, physics, stepper)
    lengths = []
    for i, pose in enumerate(poses):
        obs, _ = e.reset(options={"hole": pose, "physics": physics.take([i])})
        total, done, info = 0.0, False, {}
        while not done:
            obs, reward, done, _, info = e.step(_feedback(obs[None], gains[i : i + 1])[0])
            total -= reward
        n = e.trajectories.state.shape[1]
        lengths.append(n)
        np.testing.assert_array_equal(together.trajectories.state[i, :n], e.trajectories.state[0])
        assert together.cost[i] == total
        assert info["diverged"] == (n < e.horizon * e.substeps)
    assert len(set(lengths)) > 2 and min(lengths) < e.horizon * e.substeps  # ends differ
    e.close()

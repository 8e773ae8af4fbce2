"""The reinforcement-learning baseline (method=ppo) on a tiny budget: its job folder, its
pairing with Table I's trials, its budget in physics steps, and its saved policy."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from mcexp.core.uncertainty import sample_hole_poses
from mcexp.experiment import rl
from mcexp.experiment.config import compose_config, criteria, policy_dmp, pose_uncertainty
from mcexp.experiment.env import InsertionEnv
from mcexp.experiment.evaluate import evaluate_trials, proxy_trials, trial_poses
from mcexp.experiment.job import run_job
from mcexp.experiment.jobfolder import read_curve, read_metrics, read_rl_policy, read_trials
from mcexp.experiment.objective import Objective
from mcexp.sim.success import judge

# Not imported here: stable-baselines3 is imported the way the job imports it (rl._sb3).
pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("stable_baselines3") is None,
    reason="the rl extra is not installed (make install RL=1)",
)

TINY = [
    "+task=pih",
    "method=ppo",
    "task.chamfer_ratio=0.385",
    "rl.episodes=2",
    "rl.n_envs=2",
    "rl.n_steps=50",
    "rl.batch_size=50",
    "rl.n_epochs=2",
    "rl.curve_points=2",
    "eval.trials=3",
]


@pytest.fixture(scope="module")
def tiny_job(tmp_path_factory):
    """One tiny PPO job (2 validation poses instead of 20, to keep it short)."""
    out = tmp_path_factory.mktemp("ppo")
    cfg = compose_config(TINY)
    original = rl.validation_poses

    def two(seed, uncertainty, geometry):
        return original(seed, uncertainty, geometry, 2)

    rl.validation_poses = two
    try:
        metrics = run_job(cfg, out)
    finally:
        rl.validation_poses = original
    return cfg, out, metrics


def test_the_job_folder_reads_like_every_job(tiny_job):
    _, out, metrics = tiny_job
    assert read_metrics(out) == metrics
    assert metrics.identity.method == "ppo" and metrics.evaluation.trials == 3
    trials = read_trials(out)
    assert len(trials) == 3 and metrics.evaluation.success == int(trials.success.sum())


def test_its_trials_are_table1s_trials_and_the_straight_insertion_is_recorded(tiny_job):
    cfg, out, _ = tiny_job
    trials = read_trials(out)
    env = InsertionEnv(cfg=cfg)
    poses = trial_poses([cfg.eval.seed, cfg.seed], pose_uncertainty(cfg), env.scene.params, 3)
    np.testing.assert_allclose(trials[["dx_mm", "dy_mm"]].to_numpy(), poses[:, :2] * 1e3)
    dmp = policy_dmp(cfg)
    goal = env.scene.insertion_goal().ravel()
    straight = evaluate_trials(Objective(env.sim, dmp, poses, goal), np.zeros(dmp.shape))[0]
    assert list(trials.straight_success) == [s["success"] for s in straight]
    env.close()


def test_the_budget_is_the_dmps_physics_steps(tiny_job):
    cfg, out, metrics = tiny_job
    curve = read_curve(out)
    env = InsertionEnv(cfg=cfg)
    per_episode = env.horizon * env.substeps
    budget = rl.physics_budget(cfg, env.horizon, env.substeps)
    assert budget == 2 * per_episode
    update = cfg.rl.n_envs * cfg.rl.n_steps * env.substeps  # physics steps of one PPO update
    final = curve.physics_steps.iloc[-1]
    assert budget <= final < budget + update
    assert len(curve) == cfg.rl.curve_points and curve.physics_steps.is_monotonic_increasing
    assert metrics.training.rollouts_simulated == curve.episodes.iloc[-1] + 3
    env.close()


def test_the_saved_policy_replays_the_test_trials_without_stable_baselines3(tiny_job):
    cfg, out, _ = tiny_job
    policy = rl.SavedPolicy(read_rl_policy(out))
    env = InsertionEnv(cfg=cfg, residual=cfg.rl.residual, max_step=cfg.rl.max_step)
    poses = trial_poses([cfg.eval.seed, cfg.seed], pose_uncertainty(cfg), env.scene.params, 3)
    episodes = rl.run_episodes(env, policy, poses)
    trials = read_trials(out)
    # float32 arithmetic in another order than PyTorch's moves the actions by ~1e-7
    np.testing.assert_allclose(episodes.cost, trials.cost, rtol=1e-3)
    assert list(rl.trial_rows(episodes.trajectories, episodes.cost, poses, env.scene)) != []
    env.close()


def test_the_saved_policy_acts_as_stable_baselines3s_predict(tiny_job):
    cfg, out, _ = tiny_job
    torch, PPO, _, DummyVecEnv, _ = rl._sb3()
    arrays = read_rl_policy(out)
    policy = rl.SavedPolicy(arrays)
    env = InsertionEnv(cfg=cfg, residual=True, max_step=cfg.rl.max_step)
    model = PPO(
        "MlpPolicy",
        DummyVecEnv([lambda: env]),
        policy_kwargs={"net_arch": [cfg.rl.hidden, cfg.rl.hidden]},
        device="cpu",
    )
    state = {k[len("policy/") :]: torch.as_tensor(v) for k, v in arrays.items() if "/" in k}
    model.policy.load_state_dict(state)
    rng = np.random.default_rng(0)
    for _ in range(20):
        obs = rng.normal(0.0, 1.0, 16) * np.sqrt(arrays["obs_var"]) + arrays["obs_mean"]
        normed = np.clip(
            (obs - arrays["obs_mean"]) / np.sqrt(arrays["obs_var"] + arrays["obs_epsilon"]),
            -arrays["clip_obs"],
            arrays["clip_obs"],
        )
        expected, _ = model.predict(normed.astype(np.float32), deterministic=True)
        np.testing.assert_allclose(policy(obs), expected, atol=1e-6)
    env.close()


def test_training_is_deterministic_under_its_seed(tiny_job, tmp_path, monkeypatch):
    cfg, out, _ = tiny_job
    original = rl.validation_poses
    monkeypatch.setattr(rl, "validation_poses", lambda s, u, g: original(s, u, g, 2))
    run_job(cfg, tmp_path / "again")
    assert read_trials(tmp_path / "again").equals(read_trials(out))
    assert read_curve(tmp_path / "again").equals(read_curve(out))


def test_a_larger_budget_continues_the_same_training(tiny_job, tmp_path, monkeypatch):
    """Twice the budget in twice the curve points: its first half is the tiny job's whole
    curve, row for row (nothing in the training depends on the budget's end), so a point of a
    ten-times job's curve is what a job of that budget would end with."""
    _, out, _ = tiny_job
    original = rl.validation_poses
    monkeypatch.setattr(rl, "validation_poses", lambda s, u, g: original(s, u, g, 2))
    run_job(compose_config([*TINY, "rl.budget=2", "rl.curve_points=4"]), tmp_path / "twice")
    short, long = read_curve(out), read_curve(tmp_path / "twice")
    assert len(short) == 2 and len(long) == 4
    assert long.iloc[:2].reset_index(drop=True).equals(short)
    assert (long.physics_steps.diff().iloc[1:] == short.physics_steps.iloc[0]).all()  # it went on


def test_the_exploration_study_replays_the_test_trials_on_pytorch_to_the_last_bit(tiny_job):
    """``mcexp exploration``'s mean action comes from stable-baselines3's own network: on the
    job's test trials it pays every recorded cost exactly (NumPy's network agrees only to
    float32's rounding, test above); its exploring episodes' noise has the policy's scale."""
    from mcexp.studies.exploration import policy_episodes

    cfg, out, _ = tiny_job
    env = InsertionEnv(cfg=cfg)
    poses = trial_poses([cfg.eval.seed, cfg.seed], pose_uncertainty(cfg), env.scene.params, 3)
    env.close()
    arrays = read_rl_policy(out)
    t = policy_episodes(cfg, arrays, poses, 1, np.random.default_rng(0))
    mean = t[t["mode"] == "mean"]
    assert set(t["network"]) == {"pytorch"}
    trials = read_trials(out)
    np.testing.assert_array_equal(mean["cost"], trials["cost"])
    assert list(mean["success"]) == list(trials["success"])
    std = np.exp(arrays["policy/log_std"]).mean()
    assert t[t["mode"] == "exploring"]["exploration_std"].iloc[0] == pytest.approx(std)


@pytest.mark.parametrize(
    ("name", "how"),
    [("rl_policy.npz", "truncated"), ("rl_policy.npz", "invalid")]
    + [("metrics.json", "empty"), ("config.yaml", "invalid")],
)
def test_mcexp_exploration_refuses_a_damaged_ppo_job_in_one_line(
    tiny_job, name, how, tmp_path, capsys
):
    import shutil

    from test_damaged import damage, refusal

    from mcexp import cli

    _, out, _ = tiny_job
    job = tmp_path / "sweep" / "job"
    shutil.copytree(out, job)
    wrong = damage(job / name, how)
    line = refusal(capsys, lambda: cli.main(["exploration", str(job.parent), "--draws", "1"]))
    assert line.startswith("mcexp exploration: error: ")
    assert str(job / name) in line and wrong in line, line


def test_the_doctor_retrains_a_jobs_first_curve_point_to_the_last_bit(tiny_job, monkeypatch):
    """``mcexp doctor --train``: the first of the tiny job's two curve points is a job of half
    its budget trained alone, every column as committed (this processor made both)."""
    from mcexp.studies.doctor import retrain

    _, out, _ = tiny_job
    original = rl.validation_poses
    monkeypatch.setattr(rl, "validation_poses", lambda s, u, g: original(s, u, g, 2))
    assert len(read_curve(out)) == 2
    trained = retrain(out)
    assert trained["method"] == "ppo" and trained["rows"] == 1 and trained["curve_points"] == 2
    assert trained["same"] is True and trained["difference"] is None


def test_in_the_proxy_world_it_trains_on_drawn_physics_and_tests_in_both_worlds(
    tmp_path, monkeypatch
):
    original = rl.validation_poses
    monkeypatch.setattr(rl, "validation_poses", lambda s, u, g: original(s, u, g, 1))
    cfg = compose_config([*TINY, "world=proxy", "rl.episodes=1", "rl.curve_points=1"])
    metrics = run_job(cfg, tmp_path / "job")
    sim, proxy = read_trials(tmp_path / "job"), read_trials(tmp_path / "job", "proxy")
    assert metrics.identity.world == "proxy" and len(proxy) == len(sim) == 3
    assert metrics.evaluation.success_proxy == int(proxy.success.sum())
    env = InsertionEnv(cfg=cfg)
    poses, physics, _ = proxy_trials(cfg, env.scene.params, env.scene.params.timestep)
    np.testing.assert_allclose(proxy.latency_steps, physics.latency)  # each trial's physics
    np.testing.assert_allclose(proxy[["dx_mm", "dy_mm"]].to_numpy(), poses[:, :2] * 1e3)
    env.close()


def test_a_finished_job_is_skipped(tiny_job, monkeypatch):
    cfg, out, metrics = tiny_job

    def fail(*args):
        raise AssertionError("trained again")

    monkeypatch.setattr(rl, "_train", fail)
    assert run_job(cfg, out) == metrics


def test_the_batched_vector_env_steps_as_the_environments_one_by_one():
    """Each environment's observations, rewards, ends and resets, with the batch's costs
    priced at once and their physics in one call, against the same environments stepped
    alone (seeds ``seed + i``)."""
    from mcexp.experiment.env import Stepper

    cfg = compose_config(TINY)
    _, _, _, _, _ = rl._sb3()
    from stable_baselines3.common.vec_env import VecEnv

    stepper = Stepper(2)
    batch = rl._batched(VecEnv)(rl._make_env(cfg).replicas(3), stepper)
    alone = [rl._make_env(cfg) for _ in range(3)]
    batch.seed(7)
    obs = batch.reset()
    expected = [e.reset(seed=7 + i)[0] for i, e in enumerate(alone)]
    np.testing.assert_array_equal(obs, np.stack(expected))
    rng = np.random.default_rng(0)
    for _ in range(alone[0].horizon + 2):  # through one episode's end and its reset
        actions = rng.uniform(-0.2, 0.2, (3, 4))
        obs, rewards, dones, infos = batch.step(actions)
        for i, e in enumerate(alone):
            o, r, done, _, _ = e.step(actions[i])
            if done:
                np.testing.assert_array_equal(infos[i]["terminal_observation"], o)
                o, _ = e.reset()
            np.testing.assert_array_equal(obs[i], o)
            assert rewards[i] == np.float32(r) and dones[i] == done
    batch.close()
    stepper.close()


def test_episodes_draw_from_the_environments_generator():
    env = InsertionEnv("pih", ["task.chamfer_ratio=0.385"], residual=True)
    env.reset(seed=4)
    expected = sample_hole_poses(
        np.random.default_rng(4), pose_uncertainty(env.cfg), env.scene.params, 1
    )[0]
    np.testing.assert_array_equal(env.hole, expected)
    env.close()


def test_bench_ppo_times_both_trainings_per_physics_step(capsys):
    """``mcexp bench --ppo`` on a tiny PPO: the physics steps each side counts are the
    config's (PPO's iterations × envs × steps × substeps; the DMP's (R + 1) × S rollouts of
    the horizon), and the printed ratio is the quotient of the two per-step times."""
    from mcexp.studies import bench_rl

    tiny = ["rl.n_envs=2", "rl.n_steps=8", "rl.batch_size=16", "rl.n_epochs=1"]
    result = bench_rl.ppo_against_dmp(repeat=1, iterations=1, threads=1, overrides=tiny)
    cfg = compose_config(["+task=pih", "method=ppo", *tiny])
    substeps = round(cfg.policy.dt / cfg.physics.timestep)
    horizon = round(cfg.policy.duration / cfg.physics.timestep)
    assert result["ppo_steps_per_round"] == 2 * 8 * substeps
    assert result["dmp_steps_per_round"] == (bench_rl.R_DMP + 1) * bench_rl.S_DMP * horizon
    assert result["ppo_over_dmp"] == pytest.approx(
        result["ppo_s_per_step"] / result["dmp_s_per_step"]
    )
    assert 0 < result["ppo_train_share"] < 1
    out = capsys.readouterr().out.splitlines()
    assert out[-1].startswith("{") and f"f/g = {result['ppo_over_dmp']:.2f}" in out[-2]


def test_a_job_judges_its_trials_by_the_configs_success_criteria(tiny_job):
    """``eval``'s thresholds reach PPO's test trials and their straight insertion as they
    reach a DMP job's: with a tilt tolerance too tight for any peg, every trial that the
    default criteria pass fails, the policy's as ``misaligned``, by :func:`judge` on the same
    episodes."""
    cfg, out, _ = tiny_job
    strict = compose_config([*TINY, "eval.angle_tol_deg=0.001"])
    policy = rl.SavedPolicy(read_rl_policy(out))
    judged = {}
    for name, c in {"default": cfg, "strict": strict}.items():
        env = rl._make_env(c)
        rows, _ = rl._tested(c, env, policy)
        poses = trial_poses([c.eval.seed, c.seed], pose_uncertainty(c), env.scene.params, 3)
        episodes = rl.run_episodes(env, policy, poses)
        outcome = judge(episodes.trajectories, env.scene.params, criteria(c))
        assert [row["success"] for row in rows] == list(outcome.success)
        dmp = policy_dmp(c)
        goal = env.scene.insertion_goal().ravel()
        straight = evaluate_trials(
            Objective(env.sim, dmp, poses, goal), np.zeros(dmp.shape), criteria(c)
        )[0]
        assert [row["straight_success"] for row in rows] == [s["success"] for s in straight]
        judged[name] = rows
        env.close()
    # the check has something to catch: the default criteria pass some straight insertion
    assert any(row["straight_success"] for row in judged["default"])
    assert not any(row["straight_success"] or row["success"] for row in judged["strict"])
    passed = [i for i, row in enumerate(judged["default"]) if row["success"]]
    assert all(judged["strict"][i]["reason"] == "misaligned" for i in passed)


def test_training_leaves_no_logging_folder(monkeypatch, tmp_path):
    """stable-baselines3 makes a folder for its logs at each learn() unless the model has a
    logger of its own: a job's learner has one that writes nothing."""
    monkeypatch.setenv("SB3_LOGDIR", str(tmp_path / "sb3"))
    model, _ = rl.ppo_model(compose_config(TINY))
    model.learn(total_timesteps=100)
    assert model.num_timesteps >= 100
    assert not (tmp_path / "sb3").exists()

"""mcexp exploration: a saved PPO policy's episodes with its mean action and under its own
exploration noise, each episode's cost split into Eq. J_i's terms (no PyTorch needed: the
policy is a hand-made network in ``rl_policy.npz``'s layout)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from mcexp.core.costs import CostParams
from mcexp.experiment.config import compose_config, cost_params, pose_uncertainty, scene_params
from mcexp.experiment.evaluate import validation_poses
from mcexp.experiment.rl import SavedPolicy
from mcexp.studies import exploration
from mcexp.studies.exploration import TERMS, exploring_policy, policy_episodes, summary

HIDDEN = 8


def hand_made_policy(rng, scale: float = 0.3, log_std: float = -2.3) -> dict[str, np.ndarray]:
    """A small tanh network in the arrays a PPO job saves (16 observations, 4 actions)."""
    prefix = "policy/mlp_extractor.policy_net."
    return {
        "obs_mean": np.zeros(16),
        "obs_var": np.ones(16),
        "clip_obs": np.array(10.0),
        "obs_epsilon": np.array(1e-8),
        f"{prefix}0.weight": scale * rng.standard_normal((HIDDEN, 16)).astype(np.float32),
        f"{prefix}0.bias": np.zeros(HIDDEN, np.float32),
        f"{prefix}2.weight": scale * rng.standard_normal((HIDDEN, HIDDEN)).astype(np.float32),
        f"{prefix}2.bias": np.zeros(HIDDEN, np.float32),
        "policy/action_net.weight": scale * rng.standard_normal((4, HIDDEN)).astype(np.float32),
        "policy/action_net.bias": np.zeros(4, np.float32),
        "policy/log_std": np.full(4, log_std, np.float32),
    }


@pytest.fixture(scope="module")
def table():
    cfg = compose_config(["+task=pih", "method=ppo", "task.chamfer_ratio=0.385"])
    poses = validation_poses(0, pose_uncertainty(cfg), scene_params(cfg), 3)
    arrays = hand_made_policy(np.random.default_rng(0))
    return cfg, policy_episodes(cfg, arrays, poses, 2, np.random.default_rng(1), on_torch=False)


def test_each_episodes_terms_add_up_to_the_cost_the_environment_paid(table):
    """The study prices the recorded trajectory again (Eq. J_i at the policy's steps); the
    environment summed its rewards step by step: the two must agree."""
    _, t = table
    assert list(t["mode"]) == ["mean"] * 3 + ["exploring"] * 6
    assert list(t["pose"]) == [0, 1, 2, 0, 0, 1, 1, 2, 2] and list(t["draw"][3:]) == [0, 1] * 3
    assert not t["diverged"].any() and set(t["network"]) == {"numpy"}
    np.testing.assert_allclose(t[list(TERMS)].sum(axis=1), t["cost"], rtol=1e-9)
    assert (t[list(TERMS)] >= 0).all().all()


def test_the_terminal_bound_is_alpha1_c_a_peg_and_marks_the_saturated_episodes(table):
    cfg, t = table
    tips = ((0.0, -0.1), (0.05, -0.1))
    two = CostParams(alpha=(2.0, 1, 1, 1, 0), terminal_space="tip", tips=tips, capture=7.0)
    assert exploration._bound(two) == pytest.approx(2.0 * 7.0 * 2)
    assert exploration._bound(CostParams()) == np.inf  # Eq. Phiz does not saturate
    bound = float(t["terminal_bound"].iloc[0])
    cost = cost_params(cfg)  # the default cost is the saturating tip cost, one peg on pih
    assert cost.terminal_space == "tip" and len(cost.tips) == 1
    assert bound == pytest.approx(cost.alpha[0] * cost.capture)
    assert (t["terminal"] <= bound * (1 + 1e-12)).all()
    assert (t["saturated"] == (t["terminal"] >= 0.99 * bound)).all()


def test_exploring_adds_the_policys_own_noise_then_clips_to_the_action_space():
    arrays = hand_made_policy(np.random.default_rng(2))
    policy = SavedPolicy(arrays)
    obs = np.random.default_rng(3).standard_normal((5, 16))
    mean = policy.mean_action
    # the mean before its clip, by hand: the network's tanh layers and its action head
    prefix = "policy/mlp_extractor.policy_net."
    x = obs  # the hand-made normaliser is the identity (mean 0, variance 1, no clip reached)
    for i in (0, 2):
        x = np.tanh(x @ arrays[f"{prefix}{i}.weight"].T.astype(float))
    by_hand = x @ arrays["policy/action_net.weight"].T.astype(float)
    np.testing.assert_allclose(mean(obs), by_hand, rtol=1e-4, atol=1e-6)
    assert (np.abs(by_hand) > 1).any()  # where the clip would act, the mean is not clipped
    # the saved policy's action is that mean clipped to the action space
    np.testing.assert_allclose(policy(obs), np.clip(by_hand, -1, 1), rtol=1e-4, atol=1e-6)
    silent = exploring_policy(mean, np.full(4, -np.inf), np.random.default_rng(4))
    np.testing.assert_allclose(silent(obs), policy(obs), rtol=1e-6)
    # the noise: exp(log_std) per dimension, about an interior mean
    centre = exploring_policy(
        lambda o: np.zeros((len(o), 4)), np.log([0.1, 0.2, 0.05, 0.3]), np.random.default_rng(5)
    )
    draws = centre(np.zeros((40000, 16)))
    np.testing.assert_allclose(draws.std(axis=0), [0.1, 0.2, 0.05, 0.3], rtol=0.03)
    # a mean past the bound stays at the bound under small noise (sampled, then clipped)
    edge = exploring_policy(
        lambda o: np.full((len(o), 4), 1.5), np.log([0.1] * 4), np.random.default_rng(6)
    )
    assert (edge(np.zeros((1000, 16))) == 1.0).mean() > 0.99


def test_the_summary_counts_the_tail_above_ten_times_the_median():
    cost = np.array([1.0, 2.0, 3.0, 100.0])
    t = pd.DataFrame(
        {
            "job": "j",
            "task": "pih",
            "chamfer_ratio": 0.128,
            "method": "ppo ×1",
            "seed": 0,
            "mode": "exploring",
            "success": [True, False, False, False],
            "reason": ["success", "jammed", "jammed", "dropped"],
            "diverged": False,
            "cost": cost,
            **{term: cost / len(TERMS) for term in TERMS},
            "terminal_bound": 5.0,
            "saturated": [False, False, False, True],
            "exploration_std": 0.1,
        }
    )
    (row,) = summary(t).to_dict("records")
    assert row["median_J"] == 2.5 and row["tail"] == 0.25 and row["max_J"] == 100.0
    assert row["success"] == 0.25 and row["saturated"] == 0.25
    assert row["reasons"] == "jammed 2, dropped 1, success 1"
    assert row["mean_terminal"] == pytest.approx(cost.mean() / len(TERMS))


def test_bad_input_is_one_line(tmp_path, capsys):
    for argv, why in (
        ([str(tmp_path), "--draws", "0"], "--draws 0: must be at least 1"),
        ([str(tmp_path / "absent")], "no such folder"),
        ([str(tmp_path)], "no ppo job under"),
    ):
        with pytest.raises(SystemExit) as stop:
            exploration.main(argv)
        err = capsys.readouterr().err
        assert stop.value.code == 2 and why in err and err.count("\n") == 1, err

"""The reinforcement-learning baseline's set-up, with or without the rl extra: a job names
the extra it needs in one line, and bad settings are refused before anything is trained."""

from __future__ import annotations

import sys

import pytest

from mcexp.experiment.config import ConfigError, compose_config
from mcexp.experiment.job import run_job

TINY = ["+task=pih", "method=ppo", "task.chamfer_ratio=0.385", "rl.episodes=2", "rl.n_envs=2"]
TINY += ["rl.n_steps=50", "rl.batch_size=50", "rl.n_epochs=2", "rl.curve_points=2", "eval.trials=3"]


def test_without_the_extra_the_job_says_what_to_install(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)  # absent, installed or not
    with pytest.raises(ConfigError, match=r"method=ppo needs the rl extra.*make install RL=1"):
        run_job(compose_config(TINY), tmp_path / "job")
    assert not (tmp_path / "job" / "metrics.json").exists()


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("rl.budget=0", "rl.budget=0"),
        ("rl.batch_size=1000", "rl.batch_size=1000.*between 1 and"),
        ("rl.gamma=1.5", r"rl.gamma=1.5.*\(0, 1\]"),
        ("rl.hold=0", "rl.hold=0.*integer >= 1"),
        ("rl.hold=3", "rl.hold=3.*a divisor of the policy's 200 steps"),
    ],
)
def test_bad_rl_settings_are_refused_in_one_line(override, message, tmp_path):
    with pytest.raises(ConfigError, match=message) as err:
        run_job(compose_config([*TINY, override]), tmp_path / "job")
    assert "\n" not in str(err.value)


def test_a_key_added_later_leaves_the_digests_of_jobs_made_before_it_alone():
    """A job finished before ``rl.hold`` existed (its config has no such key) is complete under
    ``rl.hold=1``, the value it ran at, and not under any other."""
    import copy

    from omegaconf import OmegaConf

    from mcexp.experiment.job import ADDED_KEYS, _digest

    assert ADDED_KEYS[("rl", "hold")] == 1
    resolved = OmegaConf.to_container(compose_config(TINY), resolve=True)
    resolved.pop("hydra", None)
    earlier = copy.deepcopy(resolved)
    del earlier["rl"]["hold"]
    assert resolved["rl"]["hold"] == 1 and _digest(resolved) == _digest(earlier)
    resolved["rl"]["hold"] = 10
    assert _digest(resolved) != _digest(earlier)
    assert resolved["rl"] == {**earlier["rl"], "hold": 10}  # nothing else left out

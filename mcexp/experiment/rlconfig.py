"""The ``rl`` group's schema (``method=ppo``): plain data, kept apart from
:mod:`mcexp.experiment.config`, which registers it with the others."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["RLConfig", "hold_check", "rl_checks"]


@dataclass
class RLConfig:
    """``rl``: the reinforcement-learning baseline (``method=ppo``, :mod:`mcexp.experiment.rl`).

    ``budget`` multiplies ``episodes``, the robust DMP's training spend: the training
    rollouts of a robust job under ``budget=fixed`` (48 updates × (R + 1) × S = 48 × 8 × 20
    = 7,680, as R = 15 in 24 updates gave before; 3,988 was the mean of Table I's robust jobs
    under ``budget=fast``), so
    ``budget=1`` simulates the physics steps a robust DMP job spends and ``budget=10`` ten
    times that.  The rest are PPO's (stable-baselines3's names): ``n_envs`` environments of
    ``n_steps`` steps per update, ``batch_size``, ``n_epochs``, ``learning_rate``, ``gamma``,
    ``gae_lambda``, ``clip_range``, ``ent_coef``, the policy's initial ``log_std_init``, and
    ``hidden`` units in each of its two layers; ``max_step`` and ``residual`` are the
    environment's: the actions are offsets from the straight insertion's set-points of at
    most ``max_step`` = 64 mm, twice the 32 mm standard deviation of the camera's lateral
    error at the entrance (the corrections a policy may need), and ``log_std_init`` = ln 0.1
    starts exploring with a tenth of that; ``hold`` is the environment's too: the
    ``policy.dt`` intervals (10 ms) an action is held for, a divisor of the policy's 200
    steps (1: the policy acts at 100 Hz; 10: at 10 Hz, the offset held while the straight
    insertion goes on at 100 Hz); ``curve_points`` validation points on the
    learning curve."""

    budget: float = 1.0
    episodes: int = 7680
    n_envs: int = 8
    n_steps: int = 256
    batch_size: int = 256
    n_epochs: int = 10
    learning_rate: float = 3e-4
    gamma: float = 0.995
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    log_std_init: float = -2.3
    hidden: int = 64
    max_step: float = 0.064
    residual: bool = True
    hold: int = 1
    curve_points: int = 10


def rl_checks(r) -> list[tuple[bool, str, object, str]]:
    """The ``rl`` group's checks, in order, as ``(ok, key, value, accepted)``: what
    :func:`mcexp.experiment.config.validate` refuses in one line where ``ok`` is false."""
    checks = [(r.budget > 0, "rl.budget", r.budget, "> 0 (a multiple of the DMP's physics steps)")]
    for key in ("episodes", "n_envs", "n_steps", "n_epochs", "hidden", "hold", "curve_points"):
        checks.append((r[key] >= 1, f"rl.{key}", r[key], "an integer >= 1"))
    return [
        *checks,
        (
            1 <= r.batch_size <= r.n_envs * r.n_steps,
            "rl.batch_size",
            r.batch_size,
            "an integer between 1 and rl.n_envs * rl.n_steps",
        ),
        (r.learning_rate > 0, "rl.learning_rate", r.learning_rate, "> 0"),
        (0 < r.gamma <= 1, "rl.gamma", r.gamma, "in (0, 1]"),
        (0 <= r.gae_lambda <= 1, "rl.gae_lambda", r.gae_lambda, "in [0, 1]"),
        (r.clip_range > 0, "rl.clip_range", r.clip_range, "> 0"),
        (r.ent_coef >= 0, "rl.ent_coef", r.ent_coef, ">= 0"),
        (r.max_step > 0, "rl.max_step", r.max_step, "> 0 (m: the largest offset)"),
    ]


def hold_check(hold, intervals: int, key: str = "rl.hold") -> tuple[bool, str, object, str]:
    """A hold's check (``rl.hold``'s, after :func:`rl_checks`; the environment's own too): a
    whole number dividing the policy's ``intervals`` steps (``policy.duration / policy.dt``),
    as ``(ok, key, hold, accepted)``, the accepted ones listed."""
    divisors = [d for d in range(1, intervals + 1) if intervals % d == 0]
    ok = isinstance(hold, int) and not isinstance(hold, bool) and hold in divisors
    why = f"a divisor of the policy's {intervals} steps, one of {', '.join(map(str, divisors))}"
    return ok, key, hold, why

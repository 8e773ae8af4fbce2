"""PI-BB and CMA-ES: convergence, their update rules, randomness and exact checkpoints."""

import numpy as np
import pytest

from mcexp.core import optim
from mcexp.core.errors import ParamError
from mcexp.core.optim import CMAES, PIBB
from mcexp.core.optim.pibb import pibb_weights
from mcexp.experiment import checkpoint

FACTORIES = {
    "pibb": lambda mean, sigma: PIBB(mean, sigma, covariance_decay=0.97),
    "pibb-adapt": lambda mean, sigma: PIBB(mean, sigma, adapt_covariance=True, sigma_floor=1e-4),
    "pibb-reuse": lambda mean, sigma: PIBB(mean, sigma, covariance_decay=0.97, reuse=5),
    "cmaes": lambda mean, sigma: CMAES(mean, sigma),
}


def sphere(x):
    return np.sum((x - 1.5) ** 2, axis=-1)


def rosenbrock(x):
    return np.sum(100 * (x[..., 1:] - x[..., :-1] ** 2) ** 2 + (1 - x[..., :-1]) ** 2, axis=-1)


def run(opt, fun, updates, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(updates):
        samples = opt.ask(rng)
        opt.tell(samples, fun(samples))
    return opt


@pytest.mark.parametrize("name", FACTORIES)
def test_reaches_the_minimum_of_a_quadratic_in_300_updates(name):
    opt = run(FACTORIES[name](np.zeros(5), 1.0), sphere, 300)
    assert sphere(opt.mean) < 1e-3


@pytest.mark.parametrize(
    ("name", "fraction"),
    [("pibb", 0.75), ("pibb-adapt", 0.4), ("pibb-reuse", 0.75), ("cmaes", 0.05)],
)
def test_progresses_on_rosenbrock_10d_in_300_updates(name, fraction):
    """From the origin (f = 9) each optimiser cuts f(mean) to the stated fraction.

    PI-BB with decaying exploration is the slowest on this curved valley; covariance
    adaptation helps, CMA-ES is close to the minimum by then.
    """
    start = np.zeros(10)
    opt = run(FACTORIES[name](start, 0.3), rosenbrock, 300)
    assert rosenbrock(opt.mean) < fraction * rosenbrock(start)


def test_pibb_weights_closed_form():
    costs = np.array([3.0, 1.0, 2.0])
    expected = np.exp(-10 * (costs - 1.0) / 2.0)
    np.testing.assert_allclose(pibb_weights(costs, 10.0), expected / expected.sum())
    np.testing.assert_allclose(pibb_weights(np.full(4, 7.0), 10.0), 0.25)


def test_pibb_update_rules(rng):
    opt = PIBB(np.zeros(3), [0.1, 0.2, 0.3], popsize=6, eliteness=5.0, covariance_decay=0.8)
    samples = opt.ask(rng)
    costs = rng.uniform(size=6)
    cov0 = opt.covariance.copy()
    opt.tell(samples, costs)
    w = pibb_weights(costs, 5.0)
    np.testing.assert_allclose(opt.mean, w @ samples)
    np.testing.assert_allclose(opt.covariance, 0.8 * cov0)

    adapt = PIBB(
        np.ones(3), 0.5, popsize=6, adapt_covariance=True, adaptation_rate=0.4, sigma_floor=0.05
    )
    samples = adapt.ask(rng)
    adapt.tell(samples, costs)
    diff = samples - 1.0
    weighted = sum(
        wi * np.outer(d, d) for wi, d in zip(pibb_weights(costs, 10.0), diff, strict=True)
    )
    manual = 0.6 * 0.25 * np.eye(3) + 0.4 * weighted
    vals, vecs = np.linalg.eigh(manual)
    np.testing.assert_allclose(
        adapt.covariance, (vecs * np.maximum(vals, 0.05**2)) @ vecs.T, atol=1e-12
    )
    assert np.linalg.eigvalsh(adapt.covariance).min() >= 0.05**2 * (1 - 1e-9)


def test_pibb_reuse_keeps_the_best_samples_with_their_costs(rng):
    """With reuse = K the first update draws R samples, later ones R − K; the K cheapest
    candidates (new or kept) carry over with their costs, and the mean is the soft-max average
    over new, kept and the elite, the elite counted once."""
    opt = PIBB(np.zeros(3), 0.2, popsize=6, eliteness=4.0, reuse=2, elitist=True)
    first = opt.ask(rng)
    assert first.shape == (6, 3)
    costs = np.array([5.0, 1.0, 4.0, 0.5, 3.0, 2.0])
    opt.tell(first, costs, elite=(first[3], 0.5))  # the elite is one of the samples
    np.testing.assert_allclose(opt.mean, pibb_weights(costs, 4.0) @ first)  # counted once
    np.testing.assert_array_equal(opt.kept, first[[3, 1]])
    np.testing.assert_array_equal(opt.kept_costs, [0.5, 1.0])

    second = opt.ask(rng)
    assert second.shape == (4, 3) and opt.n_new == 4
    new_costs = np.array([0.7, 6.0, 0.2, 3.0])
    elite = (np.full(3, 9.0), 0.1)  # an elite that is not among the candidates
    opt.tell(second, new_costs, elite=elite)
    cand = np.concatenate([second, first[[3, 1]], elite[0][None]])
    w = pibb_weights(np.array([0.7, 6.0, 0.2, 3.0, 0.5, 1.0, 0.1]), 4.0)
    np.testing.assert_allclose(opt.mean, w @ cand)
    np.testing.assert_array_equal(opt.kept, [second[2], first[3]])  # 0.2 and 0.5
    with pytest.raises(ValueError, match=r"samples must have shape \(4, 3\)"):
        opt.tell(opt.ask(rng)[:3], np.zeros(3))
    for bad in (5, -1, 1.5):
        with pytest.raises(ParamError, match=r"reuse=.*: must be an integer in \[0, 4\]"):
            PIBB(np.zeros(3), 0.2, popsize=6, reuse=bad)


def test_pibb_without_reuse_is_unchanged_by_the_option(rng):
    """reuse = 0 draws R samples every update and follows the plain rule (mean = soft-max
    average of the samples and the elite)."""
    opt = PIBB(np.zeros(2), 0.3, popsize=5, elitist=True, covariance_decay=0.9)
    for _ in range(3):
        s = opt.ask(rng)
        assert s.shape == (5, 2)
        c = sphere(s)
        elite = (np.array([1.5, 1.4]), 0.01)
        opt.tell(s, c, elite=elite)
        w = pibb_weights(np.append(c, 0.01), 10.0)
        np.testing.assert_allclose(opt.mean, w @ np.concatenate([s, elite[0][None]]))
    assert opt.kept.shape == (0, 2)
    # an elite drawn in this very update joins once more, as every training so far had it
    s = opt.ask(rng)
    mean = opt.mean
    opt.tell(s, sphere(s), elite=(s[0], float(sphere(s[0]))))
    cov = 0.9 * np.diag(np.full(2, 0.3**2)) * 0.9**3
    np.testing.assert_allclose(opt.covariance, cov)
    w = pibb_weights(np.append(sphere(s), sphere(s[0])), 10.0)
    np.testing.assert_allclose(opt.mean, w @ np.concatenate([s, s[:1]]))
    assert not np.allclose(opt.mean, mean)


def test_pibb_samples_follow_the_distribution(rng):
    cov = np.array([[0.04, 0.01], [0.01, 0.09]])
    opt = PIBB(np.array([1.0, -2.0]), 1.0, popsize=20000)
    opt.covariance = cov
    samples = opt.ask(rng)
    np.testing.assert_allclose(samples.mean(axis=0), [1.0, -2.0], atol=0.01)
    np.testing.assert_allclose(np.cov(samples.T), cov, atol=0.004)


@pytest.mark.parametrize("name", FACTORIES)
def test_randomness_comes_only_from_the_generator(name):
    np.random.seed(7)  # noqa: NPY002 (the legacy global state must stay untouched)
    before = np.random.get_state()[1].copy()  # noqa: NPY002
    a = FACTORIES[name](np.zeros(4), 0.5).ask(np.random.default_rng(3))
    b = FACTORIES[name](np.zeros(4), 0.5).ask(np.random.default_rng(3))
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(np.random.get_state()[1], before)  # noqa: NPY002


@pytest.mark.parametrize("name", FACTORIES)
def test_checkpoint_round_trip_gives_identical_next_samples(name, tmp_path):
    opt = FACTORIES[name](np.linspace(-1, 1, 6), 0.4)
    rng = np.random.default_rng(11)
    for _ in range(7):
        s = opt.ask(rng)
        opt.tell(s, rosenbrock(s))
    checkpoint.save_optimizer(tmp_path / "opt", opt, rng, extra={"update": 7})
    restored, rng2, extra = checkpoint.load_optimizer(tmp_path / "opt")
    assert extra == {"update": 7}
    assert type(restored) is type(opt) and restored.updates == opt.updates == 7
    np.testing.assert_array_equal(restored.mean, opt.mean)
    for _ in range(3):
        a, b = opt.ask(rng), restored.ask(rng2)
        np.testing.assert_array_equal(a, b)
        opt.tell(a, rosenbrock(a))
        restored.tell(b, rosenbrock(b))
    np.testing.assert_array_equal(restored.mean, opt.mean)
    with np.load(tmp_path / "opt.npz", allow_pickle=False) as data:
        assert all(data[k].dtype != object for k in data.files)


def test_corrupt_checkpoint_is_detected(tmp_path):
    opt = PIBB(np.zeros(3), 0.1)
    checkpoint.save_optimizer(tmp_path / "opt", opt)
    (tmp_path / "opt.npz").write_bytes(b"not a zip file")
    with pytest.raises(checkpoint.CheckpointError, match="cannot read NPZ"):
        checkpoint.load_optimizer(tmp_path / "opt")
    checkpoint.save_optimizer(tmp_path / "opt", opt)
    (tmp_path / "opt.json").write_text('{"optimizer": {"type": "pib')
    with pytest.raises(checkpoint.CheckpointError, match="cannot read JSON"):
        checkpoint.load_optimizer(tmp_path / "opt")
    checkpoint.save_optimizer(tmp_path / "opt", opt)
    (tmp_path / "opt.json").write_text('{"optimizer": {"type": "pibb"}}')
    with pytest.raises(checkpoint.CheckpointError, match="inconsistent"):
        checkpoint.load_optimizer(tmp_path / "opt")


@pytest.mark.parametrize("cls", [PIBB, CMAES])
def test_bad_input_is_rejected(cls, rng):
    with pytest.raises(ParamError, match=r"^popsize=1: must be an integer >= 2") as err:
        cls(np.zeros(3), 0.1, popsize=1)
    assert err.value.field == "popsize" and err.value.value == 1
    with pytest.raises(ParamError, match=r"^sigma=\[0.1, 0.0, 0.1\]: must be > 0"):
        cls(np.zeros(3), [0.1, 0.0, 0.1])
    with pytest.raises(ParamError, match=r"^sigma=inf: must be > 0 and finite"):
        cls(np.zeros(3), np.inf)
    opt = cls(np.zeros(3), 0.1, popsize=4)
    samples = opt.ask(rng)
    with pytest.raises(ValueError, match=r"samples must have shape \(4, 3\)"):
        opt.tell(samples[:3], np.zeros(3))
    with pytest.raises(ValueError, match="costs must be finite"):
        opt.tell(samples, [0.0, np.nan, 1.0, 2.0])


@pytest.mark.parametrize(
    ("option", "value", "accepted"),
    [
        ("eliteness", 0.0, "> 0 and finite"),
        ("eliteness", np.inf, "> 0 and finite"),
        ("covariance_decay", 1.5, "in (0, 1]"),
        ("covariance_decay", 0.0, "in (0, 1]"),
        ("adaptation_rate", 0.0, "in (0, 1]"),
        ("adaptation_rate", np.nan, "in (0, 1]"),
        ("sigma_floor", -0.1, ">= 0 and finite"),
        ("sigma_floor", np.inf, ">= 0 and finite"),
    ],
)
def test_pibb_refuses_a_bad_option_naming_it(option, value, accepted):
    with pytest.raises(ParamError) as err:
        PIBB(np.zeros(3), 0.1, **{option: value})
    assert str(err.value) == f"{option}={value!r}: must be {accepted}"
    assert err.value.field == option


def test_make_optimizer_names():
    assert isinstance(optim.make_optimizer("cmaes", np.zeros(2), 0.1), CMAES)
    with pytest.raises(ValueError, match=r"unknown optimizer 'nes'; accepted: \['cmaes', 'pibb'\]"):
        optim.make_optimizer("nes", np.zeros(2), 0.1)


def test_cmaes_per_dimension_sigma(rng):
    opt = CMAES(np.zeros(2), [1.0, 0.01], popsize=4000)
    samples = opt.ask(rng)
    np.testing.assert_allclose(samples.std(axis=0), [1.0, 0.01], rtol=0.05)

"""The reality-gap world: ranges, draws, latency, and the simulator under per-trial physics."""

import numpy as np
import pytest
from omegaconf import OmegaConf

from mcexp.core.world import (
    RELATIVE,
    TrialPhysics,
    WorldError,
    WorldRanges,
    apply_bias,
    delay,
    sample_bias,
    sample_physics,
)
from mcexp.experiment.config import ConfigError, world_ranges
from mcexp.sim.rollout import Simulator
from mcexp.sim.scene import build_scene

PROXY = WorldRanges("proxy", 0.3, 0.3, 0.2, 0.3, 0.2, 0.001, 0.02, 1e-4, 5e-4, 1.0)


@pytest.fixture(scope="module")
def sim():
    with Simulator(build_scene("pih", settle_time=0.1), nthread=2) as s:
        yield s


def _controls(sim, b, n, rng):
    """Start set points with a smooth random excursion (m) per rollout."""
    t = np.linspace(0, 1, n)[None, :, None]
    wiggle = 0.004 * np.sin(2 * np.pi * t * rng.uniform(0.5, 2, size=(b, 1, 4)))
    return sim.u0.reshape(1, 1, 4) + wiggle - np.array([0, 0.01, 0, 0.01]) * t


def test_zero_ranges_draw_the_model():
    ph = sample_physics(np.random.default_rng(0), WorldRanges("proxy"), 7, 0.002)
    assert all(ph.is_nominal(i) for i in range(7))
    assert not ph.latency.any()
    assert not sample_bias(np.random.default_rng(0), WorldRanges("proxy")).any()


def test_draws_stay_in_their_ranges_and_one_range_changes_no_other_draw():
    n = 4000
    ph = sample_physics(np.random.default_rng(1), PROXY, n, 0.002)
    for key in RELATIVE:
        values = getattr(ph, key)
        r = getattr(PROXY, key)
        assert values.min() >= 1 - r and values.max() <= 1 + r
        assert values.min() < 1 - 0.9 * r and values.max() > 1 + 0.9 * r  # the whole range
    assert np.abs(ph.grasp).max() <= PROXY.grasp_offset
    assert set(np.unique(ph.latency)) == set(range(11))  # 0 … 20 ms in 2 ms steps
    alone = sample_physics(np.random.default_rng(1), PROXY.only("kc"), n, 0.002)
    np.testing.assert_array_equal(alone.kc, ph.kc)
    assert all(alone.hole_mu == 1) and not alone.latency.any()


def test_sim_world_refuses_ranges_and_bad_ranges_name_their_key():
    with pytest.raises(WorldError, match=r"^world\.kc=0\.2: must be 0 in world=sim"):
        WorldRanges("sim", kc=0.2)
    with pytest.raises(WorldError, match=r"^world\.pad_mu=1\.2: must be in \[0, 1\)"):
        WorldRanges("proxy", pad_mu=1.2)
    with pytest.raises(WorldError, match=r"^world\.latency=-0\.01: must be >= 0"):
        WorldRanges("proxy", latency=-0.01)
    with pytest.raises(WorldError, match=r"^world\.name='mars'"):
        WorldRanges("mars")
    cfg = OmegaConf.create({"world": {"name": "proxy", "mass": float("nan")}})
    with pytest.raises(ConfigError, match=r"^world\.mass=nan"):
        world_ranges(cfg)


def test_delay_shifts_by_exactly_d_steps():
    rng = np.random.default_rng(2)
    u = rng.normal(size=(3, 50, 4))
    u0 = rng.normal(size=4)
    out = delay(u, np.array([0, 3, 60]), u0)
    np.testing.assert_array_equal(out[0], u[0])
    np.testing.assert_array_equal(out[1, 3:], u[1, :-3])
    np.testing.assert_array_equal(out[1, :3], np.broadcast_to(u0, (3, 4)))
    np.testing.assert_array_equal(out[2], np.broadcast_to(u0, (50, 4)))  # later than the end


def test_bias_moves_the_uncertainty_frame_rigidly():
    lever = 0.055
    poses = np.array([[0.001, -0.0005, 0.05], [0.0, 0.0, -0.02]])
    bias = np.array([0.0004, 0.0, 0.01])
    moved = apply_bias(poses, bias, lever)
    # independent: the frame sits `lever` above the entrance along the fixture's axis
    frame = poses[:, :2] + lever * np.stack([-np.sin(poses[:, 2]), np.cos(poses[:, 2])], -1)
    frame = frame + bias[:2]
    theta = poses[:, 2] + bias[2]
    entrance = frame - lever * np.stack([-np.sin(theta), np.cos(theta)], -1)
    np.testing.assert_allclose(moved[:, :2], entrance, atol=1e-15)
    np.testing.assert_allclose(moved[:, 2], theta)


def test_zero_ranges_reproduce_sim_bit_for_bit(sim):
    rng = np.random.default_rng(3)
    u = _controls(sim, 4, 300, rng)
    poses = rng.normal(size=(4, 3)) * [3e-4, 3e-4, 0.06]
    plain = sim.rollout(u, poses)
    zero = sample_physics(rng, WorldRanges("proxy"), 4, sim.scene.params.timestep)
    proxy = sim.rollout(u, poses, zero)
    np.testing.assert_array_equal(proxy.state, plain.state)
    np.testing.assert_array_equal(proxy.sensordata, plain.sensordata)
    np.testing.assert_array_equal(proxy.controls, plain.controls)


def test_latency_of_d_steps_applies_the_controls_d_steps_late(sim):
    rng = np.random.default_rng(4)
    n, d = 200, 7
    u = _controls(sim, 1, n, rng)
    ph = TrialPhysics.nominal(1)
    late = TrialPhysics(**{**ph.__dict__, "latency": np.array([d])})
    traj = sim.rollout(u, np.zeros(3), late)
    np.testing.assert_array_equal(traj.controls.reshape(1, n, 4)[0, d:], u[0, : n - d])
    np.testing.assert_array_equal(
        traj.controls.reshape(1, n, 4)[0, :d], np.tile(sim.u0.ravel(), (d, 1))
    )
    # and the physics is that of the shifted controls, step for step
    shifted = np.concatenate([np.tile(sim.u0.ravel(), (1, d, 1)), u[:, : n - d]], axis=1)
    np.testing.assert_array_equal(traj.state, sim.rollout(shifted, np.zeros(3)).state)


def test_per_trial_physics_matches_the_slow_twin(sim):
    rng = np.random.default_rng(5)
    u = _controls(sim, 3, 150, rng)
    poses = rng.normal(size=(3, 3)) * [3e-4, 3e-4, 0.06]
    ph = sample_physics(rng, PROXY, 3, sim.scene.params.timestep)
    fast = sim.rollout(u, poses, ph)
    slow = sim.rollout_reference(u, poses, ph)
    np.testing.assert_allclose(fast.state, slow.state, rtol=0, atol=1e-9)


def test_physics_reaches_mujoco_as_model_parameters(sim):
    scene = sim.scene
    ph = TrialPhysics.nominal(1)
    ph = TrialPhysics(
        **{
            **ph.__dict__,
            "pad_mu": np.array([[1.3, 0.8]]),
            "hole_mu": np.array([0.7]),
            "kc": np.array([[1.2, 0.9]]),
            "damping": np.array([[0.7, 1.1]]),
            "mass": np.array([1.2]),
        }
    )
    m, _ = sim._model_and_start(np.zeros(3), ph, 0)
    m0 = scene.model
    p = scene.params
    assert m.geom("pad1").friction[0] == pytest.approx(1.3 * p.mu)
    assert m.geom("pad2").friction[0] == pytest.approx(0.8 * p.mu)
    assert m.geom("wall0_lower").friction[0] == pytest.approx(0.7 * p.mu_hole)
    assert m.actuator("pad1_z").gainprm[0] == pytest.approx(1.2 * p.kc)
    assert m.actuator("pad1_x").biasprm[1] == pytest.approx(-1.2 * p.kc)
    assert m.actuator("pad2_x").biasprm[2] == pytest.approx(-1.1 * p.damping)
    assert m.body("object").mass[0] == pytest.approx(1.2 * m0.body("object").mass[0])
    assert m0.geom("pad1").friction[0] == p.mu  # the scene's own model is untouched


def test_resettled_start_is_at_rest(sim):
    """Under stiffer arms the pads' squeeze is at rest after the re-settle (a second one moves
    them sideways by nothing), and they creep along the faces no faster than from the model's
    own start (soft contacts let a held object's pads creep; that is the model, not the
    re-settle)."""
    ph = TrialPhysics.nominal(1)

    def resettle(start, kc, grasp):
        trial = TrialPhysics(
            **{**ph.__dict__, "kc": np.array([[kc, kc]]), "grasp": np.array([grasp])}
        )
        again = Simulator.__new__(Simulator)
        again.__dict__.update({**sim.__dict__, "_starts": {}, "initial_state": start})
        return again._model_and_start(np.zeros(3), trial, 0)[1][0]

    state = resettle(sim.initial_state, 1.2, 1e-3)
    np.testing.assert_allclose(
        state[sim._layout.object], sim.scene.start_pose() - [0, 1e-3, 0], atol=1e-15
    )
    pads = sim._layout.pads
    second = resettle(state, 1.2, 1e-3)
    assert np.abs(second[pads[:, 0]] - state[pads[:, 0]]).max() < 1e-7
    creep = np.abs(resettle(sim.initial_state, 1 + 1e-12, 0.0) - sim.initial_state)[pads[:, 1]]
    assert np.abs(second[pads[:, 1]] - state[pads[:, 1]]).max() <= 1.5 * creep.max()

"""Scenes, batched rollouts against their slow twin, divergence, rendering."""

import mujoco
import numpy as np
import pytest
from physics_helpers import straight_insertion

from mcexp.core.dmp import DMP
from mcexp.sim.rollout import Simulator
from mcexp.sim.scene import TASKS, build_scene, fixture_quat


@pytest.fixture(scope="module")
def pih():
    scene = build_scene("pih")
    with Simulator(scene) as sim:
        yield sim


@pytest.mark.parametrize("task", sorted(TASKS))
def test_every_task_compiles_with_named_elements(task):
    scene = build_scene(task)
    m = scene.model
    groups = {
        "body": m.nbody,
        "joint": m.njnt,
        "geom": m.ngeom,
        "actuator": m.nu,
        "site": m.nsite,
        "sensor": m.nsensor,
    }
    for kind, count in groups.items():
        names = [getattr(m, kind)(i).name for i in range(count)]
        assert all(names), f"an unnamed {kind} in {task}"
        assert len(set(names)) == len(names)
    assert scene.actuators == ["pad1_x", "pad1_z", "pad2_x", "pad2_z"]
    assert m.nq == m.nv == 9


def test_contact_radius_and_thin_handle_crossing():
    assert build_scene("pih").params.r == pytest.approx(0.039 + 0.008)
    thin = build_scene("thin").params
    assert thin.r < 0.025  # squeezing at l0 = 25 mm per side crosses the controls
    mm = build_scene("mmpih", n_pegs=3).params
    assert mm.grasp == pytest.approx(2 * 0.12 + 0.078)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"chamfer_ratio": 0.0}, "chamfer_ratio=0.0: must be > 0"),
        ({"chamfer_ratio": 0.9}, "walls, which would vanish; must be < 0.769"),
        ({"clearance": -0.001}, "wider than its hole"),
        ({"mu": -0.1}, r"mu=-0.1: must be >= 0"),
        ({"n_pegs": 3, "peg_spacing": 0.08}, "no wall between holes"),
        ({"timestep": 0.004}, "contact_timeconst"),
        ({"bogus": 1}, "unknown scene parameter"),
    ],
)
def test_bad_scene_parameters_are_rejected(overrides, message):
    with pytest.raises(ValueError, match=message):
        build_scene("pih", **overrides)
    with pytest.raises(ValueError, match="unknown task 'pegs'; accepted"):
        build_scene("pegs")


def test_fixture_pose_moves_the_hole_without_recompiling(pih):
    scene = pih.scene
    m = pih._model_for([0.01, -0.02, 0.3])
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    site = d.site("hole0").xpos
    np.testing.assert_allclose(site[[0, 2]], [0.01, -0.02], atol=1e-12)
    np.testing.assert_allclose(fixture_quat(0.3), m.body_quat[scene.fixture_id])
    assert m is not scene.model and scene.model.body_pos[scene.fixture_id].tolist() == [0, 0, 0]


def test_batched_rollout_equals_the_slow_reference(pih, rng):
    dmp = DMP(4, 5, 0.6, pih.scene.params.timestep)
    theta = rng.normal(scale=0.003, size=(3, 4, 5))
    goal = pih.u0.ravel() + [0.0, -0.03, 0.0, -0.03]
    controls = dmp.rollout(theta, pih.u0.ravel(), goal)[:, 1:]
    poses = np.array([[0, 0, 0], [0.002, -0.01, 0.05], [-0.004, 0.0, -0.06]])
    fast = pih.rollout(controls, poses)
    slow = pih.rollout_reference(controls, poses)
    np.testing.assert_array_equal(fast.state, slow.state)
    np.testing.assert_array_equal(fast.normal_force, slow.normal_force)
    assert fast.z.shape == (3, dmp.n_steps - 1, 3) and not fast.diverged.any()


def test_start_is_a_settled_grasp_at_rest(pih):
    p = pih.scene.params
    np.testing.assert_allclose(pih.z0, pih.scene.start_pose(), atol=1e-12)
    nq = pih.scene.model.nq
    np.testing.assert_allclose(pih.initial_state[1 + nq : 1 + 2 * nq], 0.0)  # at rest
    traj = pih.rollout(np.tile(pih.u0.ravel(), (1, 1, 1)), [0, 0, 0])
    assert traj.normal_force[0, 0] == pytest.approx([p.kc * p.squeeze] * 2, rel=0.05)


def test_a_diverging_rollout_is_flagged_not_raised(pih):
    good = np.tile(pih.u0.ravel(), (20, 1))
    flung = good.copy()
    flung[5:] = 1e6  # an absurd target: the pads are flung away at absurd speed
    rejected = good.copy()
    rejected[5:, 0] = np.nan  # MuJoCo zeroes such a control with a warning
    traj = pih.rollout(np.stack([good, flung, rejected]), [0, 0, 0])
    assert traj.diverged.tolist() == [False, True, True]


def test_controls_of_the_wrong_shape_are_rejected(pih):
    with pytest.raises(ValueError, match=r"controls must have shape \(B, n_steps, 4\)"):
        pih.rollout(np.zeros((2, 10, 3)), [0, 0, 0])


def test_render_a_small_frame_and_a_video(pih, tmp_path):
    from mcexp.sim.render import render_frames, save_video

    controls = straight_insertion(pih, duration=0.2, hold=0.0)
    traj = pih.rollout(controls[None], [0, 0, 0])
    frames = render_frames(pih.scene, traj, stride=50, width=64, height=48)
    assert frames.shape == (3, 48, 64, 3) and frames.dtype == np.uint8
    assert frames.std() > 5  # an image, not a blank
    red = (frames[..., 0] > 150) & (frames[..., 1] < 80) & (frames[..., 2] < 80)
    assert red.any()  # the control targets are drawn
    for name in ("clip.gif", "clip.mp4"):
        path = save_video(tmp_path / name, frames)
        assert path.stat().st_size > 100
    with pytest.raises(ValueError, match=r"must end in \.mp4 or \.gif"):
        save_video(tmp_path / "clip.avi", frames)

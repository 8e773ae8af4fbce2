"""The planar scenes in Drake (:mod:`mcexp.studies.drake`): the grasp at rest against the
quasi-static model, a straight insertion, a deterministic replay, and the missing extra."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

import numpy as np
import pytest

from mcexp.core import model as quasistatic
from mcexp.core.dmp import DMP
from mcexp.core.params import TASKS

HAVE_DRAKE = importlib.util.find_spec("pydrake") is not None
needs_drake = pytest.mark.skipif(not HAVE_DRAKE, reason="needs the drake extra (pydrake)")


def test_missing_extra_says_what_to_install():
    """Without pydrake, building a scene fails in one line that names the install."""
    code = (
        "import sys; sys.modules['pydrake'] = None\n"
        "from mcexp.studies.drake import DrakeMissing, DrakeScene\n"
        "try:\n    DrakeScene('pih')\nexcept DrakeMissing as err:\n    print(err)\n"
        "else:\n    raise SystemExit('no error')\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 1
    assert "pip install -e '.[drake]'" in lines[0]


@pytest.fixture(scope="module")
def scenes():
    """The Drake scene of each task, built (and settled) once per module."""
    if not HAVE_DRAKE:
        pytest.skip("needs the drake extra (pydrake)")
    from mcexp.studies.drake import DrakeScene

    built = {}

    def scene(task):
        if task not in built:
            built[task] = DrakeScene(task)
        return built[task]

    return scene


@pytest.fixture(scope="module")
def pih(scenes):
    return scenes("pih")


@needs_drake
@pytest.mark.parametrize("task", ["pih", "mmpih"])
def test_rest_holds_the_peg_with_the_models_squeeze(task, scenes):
    """Held at the start's controls ``u0`` for 0.4 s, the object rests where the quasi-static
    model's equilibrium (Eq. W_z) puts it, lowered by its weight on the two springs, and the
    pads press with the model's ``k_c · squeeze``.

    Independent calculation: :func:`mcexp.core.model.solve_equilibrium` of ``W`` (no
    gravity), then one Newton step of ``W + m g y`` with ``∂zzW`` (Eq. Hessian; exact, since
    ``W`` is quadratic in the translation): ``Δy = −m g / (2 k_c)``.  The model's pad forces
    are ``f_i = k_c (u_i − c_i(z))`` (Eq. f_i).

    Tolerances: the model's rigid contact puts the pad pivots at ``c_i``; Drake's compliant
    contact lets them sink by the penetration ``δ``, which the scene asks to be well under a
    millimetre (:class:`~mcexp.core.params.SceneParams`: ``contact_timeconst``), so the
    normal force within ``k_c · 1 mm`` = 1 N (4 %).  Both pads sink alike and move with the
    object, so the sink leaves the pose where the model puts it: within 0.1 mm (a tenth of
    the sink's bound: what is left is the friction's regularised creep and the pads' tilt)
    and 0.5 mrad (0.1 mm over the pads' 94 mm or more apart).  The
    tangential force carries the weight, ``m g / 2`` per pad, within 2 %: the springs'
    vertical share is exact, only the pads' tilt moves it.  Drake's contact results,
    evaluated after each step, scatter by about 0.7 N (one standard deviation) about the
    springs' force while the pivots stay still to a micrometre, so they are averaged over
    the last 0.1 s and held to 5 % of the springs'.
    """
    scene = scenes(task)
    p = scene.params
    n = round(0.4 / p.timestep)
    traj = scene.rollout(np.broadcast_to(scene.u0.ravel(), (n, 4)), forces=True)
    assert not traj.diverged[0]
    z0 = scene.scene.start_pose()
    points = scene.scene.points
    z_star = quasistatic.solve_equilibrium(scene.u0, points, p.kc, z0)
    h = quasistatic.hessian_zz(z_star, scene.u0, points, p.kc)
    load = np.array([0.0, p.mass * p.gravity, 0.0])  # ∂z of the weight's potential m g y
    z_model = z_star - np.linalg.solve(h, quasistatic.grad_z(z_star, scene.u0, points, p.kc) + load)
    f_model = p.kc * (scene.u0 - quasistatic.contact_points(z_model, points))

    z = traj.z[0, -1]
    np.testing.assert_allclose(z[:2], z_model[:2], atol=1e-4)
    assert abs(z[2] - z_model[2]) < 5e-4
    assert np.abs(traj.velocity[0, -1, :2]).max() < 1e-3  # at rest (measured: 1e-4 m/s)

    normals = quasistatic.contact_normals(z_model, scene.scene.normals)
    normal_model = -np.sum(f_model * normals, axis=-1)  # the pads push into the faces
    np.testing.assert_allclose(normal_model, p.kc * p.squeeze, rtol=1e-9)
    spring = p.kc * (traj.controls[0, -1] - traj.pivots[0, -1])  # the springs on the pads
    np.testing.assert_allclose(-np.sum(spring * normals, axis=-1), normal_model, atol=p.kc * 1e-3)
    np.testing.assert_allclose(spring[:, 1], f_model[:, 1], rtol=0.02)
    np.testing.assert_allclose(f_model[:, 1], 0.5 * p.mass * p.gravity, rtol=1e-9)

    window = slice(-round(0.1 / p.timestep), None)
    reported = traj.pad_force[0, window].mean(axis=0)
    np.testing.assert_allclose(reported, spring, rtol=0.05, atol=0.05)


@needs_drake
@pytest.mark.parametrize("task", ["pih", "mmpih"])
def test_straight_insertion_at_zero_offset_succeeds(task, scenes):
    """The DMP at Θ = 0 into a hole exactly where it is estimated ends inside the bore,
    upright and held, by the project's own judgement."""
    from mcexp.studies.drake import straight_controls

    scene = scenes(task)
    controls = straight_controls(scene.params)
    # The default DMP (T = 2 s) at Θ = 0 ends exactly at the goal: a full insertion's grasp.
    assert controls.shape == (round(2.0 / scene.params.timestep), 4)
    np.testing.assert_array_equal(controls[-1], scene.scene.insertion_goal().ravel())
    outcome = scene.judge(scene.rollout(controls, np.zeros(3)))
    assert outcome.reason.tolist() == ["success"]
    p = scene.params
    # The goal puts the tips a full insertion deep: within 1 mm of it (the pads sink into the
    # grasp block by under a millimetre, so the tips reach a little less far).
    np.testing.assert_allclose(outcome.depth[0], p.insertion_depth, atol=1e-3)


@needs_drake
def test_replay_is_deterministic(pih):
    """A shaped policy (random weights) replays bit for bit, in the same scene and in a fresh
    one, with the fixture off its estimate."""
    from mcexp.studies.drake import DrakeScene, physics_controls

    p = pih.params
    dmp = DMP(4, 4, duration=0.3, dt=0.01)
    theta = np.random.default_rng(0).normal(0.0, 0.01, dmp.shape)
    goal = pih.scene.insertion_goal()
    controls = physics_controls(dmp, theta, pih.u0, goal, p.timestep)
    pose = np.array([0.002, 0.0, 0.01])
    first = pih.rollout(controls, pose)
    again = pih.rollout(controls, pose)
    fresh = DrakeScene(p).rollout(controls, pose)
    for other in (again, fresh):
        for name in ("z", "pivots", "velocity", "controls"):
            np.testing.assert_array_equal(getattr(first, name), getattr(other, name))
    assert np.isfinite(first.z).all()


@needs_drake
def test_bad_controls_say_so_in_one_line(pih):
    with pytest.raises(ValueError, match=r"controls must have shape") as err:
        pih.rollout(np.zeros((5, 3)))
    assert "\n" not in str(err.value)
    with pytest.raises(ValueError, match=r"fixture_poses must have shape"):
        pih.rollout(np.zeros((5, 4)), np.zeros(2))


def test_unknown_task_is_refused():
    if not HAVE_DRAKE:
        pytest.skip("needs the drake extra (pydrake)")
    from mcexp.studies.drake import DrakeScene

    with pytest.raises(ValueError, match="unknown task 'nope'"):
        DrakeScene("nope")
    assert "mmpih" in TASKS


@pytest.fixture(scope="module")
def smoke_job(tmp_path_factory):
    """A finished smoke job (2 updates, 2 held-out trials, a 0.4 s DMP)."""
    if not HAVE_DRAKE:
        pytest.skip("needs the drake extra (pydrake)")
    from mcexp.experiment.config import compose_config
    from mcexp.experiment.job import run_job

    out = tmp_path_factory.mktemp("drake") / "job"
    run_job(compose_config(["+task=pih", "+experiment=smoke"]), out, progress=False)
    return out


@needs_drake
def test_job_folder_replays_deterministically(smoke_job, pih):
    """A job folder's policy: its set points are those MuJoCo's objective applies, and its
    Drake replay on its held-out trials gives identical arrays twice."""
    from mcexp.experiment.jobfolder import load_policy
    from mcexp.experiment.objective import Objective
    from mcexp.sim.rollout import Simulator
    from mcexp.studies.drake import job_controls, simulate_job

    params, controls, poses = job_controls(smoke_job)
    assert params == pih.params and poses.shape == (2, 3)
    dmp, theta, _, goal = load_policy(smoke_job)
    with Simulator(pih.scene, nthread=1) as sim:
        expected = Objective(sim, dmp, poses, goal).controls(theta[None])[0]
    np.testing.assert_array_equal(controls, expected)
    _, first, outcome = simulate_job(smoke_job, pih)
    _, again, _ = simulate_job(smoke_job, pih)
    for name in ("z", "pivots", "velocity", "controls", "diverged"):
        np.testing.assert_array_equal(getattr(first, name), getattr(again, name))
    assert outcome.reason.shape == (2,)


@needs_drake
def test_straight_insertion_beyond_the_chamfer_fails(pih):
    """A hole offset by the chamfer, half the clearance and half the peg puts the peg's axis
    over the chamfer's outer edge (its near corner 9 mm inside the bore's edge): it comes down on
    the wall's flat top, cannot enter, and the judgement says so (the tip ends above the bore
    entrance)."""
    from mcexp.studies.drake import straight_controls

    p = pih.params
    offset = p.chamfer + 0.5 * p.clearance + 0.5 * p.peg_width
    outcome = pih.judge(pih.rollout(straight_controls(p), np.array([offset, 0.0, 0.0])))
    assert not outcome.success[0]
    assert outcome.reason[0] in ("jammed", "misaligned")
    assert outcome.depth[0, 0] < 0


@needs_drake
@pytest.mark.parametrize("task", ["pih", "mmpih"])
def test_object_inertia_is_mujocos(task):
    """The Drake object's centre of mass and principal inertias are those MuJoCo compiles
    from the same boxes at one density (MuJoCo's ``x, y, z`` are Drake's ``x, −z, y``)."""
    from mcexp.sim.scene import build_scene
    from mcexp.studies.drake_plant import object_inertia

    p = TASKS[task]
    model = build_scene(p).model
    body = model.body("object").id
    com, inertia = object_inertia(p)
    np.testing.assert_allclose(com, model.body_ipos[body][[0, 2]], atol=1e-12)
    np.testing.assert_allclose(sorted(inertia), sorted(model.body_inertia[body]), rtol=1e-9)

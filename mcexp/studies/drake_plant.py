"""The Drake ``MultibodyPlant`` of a planar scene: bodies, joints, pads, fixture and contact.

:func:`build_plant` is what :class:`mcexp.studies.drake.DrakeScene` builds for each fixture
pose; that module's docstring describes the scene (the plane, the bodies, the contact model
and why).  This one needs pydrake (the ``drake`` extra): it is imported only once
:mod:`mcexp.studies.drake` has checked that pydrake is there.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import mujoco
import numpy as np
from pydrake.geometry import (
    AddCompliantHydroelasticProperties,
    AddContactMaterial,
    AddRigidHydroelasticProperties,
    Box,
    CollisionFilterDeclaration,
    GeometrySet,
    ProximityProperties,
)
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import (
    AddMultibodyPlantSceneGraph,
    ContactModel,
    CoulombFriction,
    DiscreteContactApproximation,
)
from pydrake.multibody.tree import (
    PdControllerGains,
    PlanarJoint,
    PrismaticJoint,
    RevoluteJoint,
    RotationalInertia,
    SpatialInertia,
    UnitInertia,
)
from pydrake.systems.framework import DiagramBuilder

from mcexp.core.params import SceneParams
from mcexp.sim.scene import Scene, _fixture_geoms

__all__ = [
    "CARRIAGE_MASS",
    "HUNT_CROSSLEY_DISSIPATION",
    "HYDROELASTIC_MODULUS",
    "Handles",
    "build_plant",
    "fixture_boxes",
    "object_inertia",
]

HYDROELASTIC_MODULUS = 5e6
"""Pa: the compliant object's hydroelastic modulus.  Measured at rest on pih (2.5 ms step):
each pad's pivot sits 0.52 mm inside its contact point ``c_i``, under the millimetre the
scene's contacts ask for.  Five times stiffer (2.5e7 Pa) brought it only to 0.41 mm (the sink
is not inversely proportional to the modulus here; why was not studied) and made the
reported contact forces scatter more, so the softer value stays."""

HUNT_CROSSLEY_DISSIPATION = 10.0
"""s/m: every contact's Hunt–Crossley dissipation, set rather than left to Drake's default."""

CARRIAGE_MASS = 3e-3
"""kg: each of the two bodies between a pad's joints (6 % of a pad: the pad's ``x`` motion
moves 12 % more mass than MuJoCo's, its ``y`` motion 6 %).  Lighter carriages make SAP fail
to converge: at 1e-4 kg in the straight insertion on the 0.385 chamfer; at 1e-3 kg on 2 of
the 20 held-out trials of the robust pih 0.128 seed 0 policy and on a straight insertion 6 mm
off centre on pih 0.385 (there at 1.25 and 0.625 ms too), the peg slow against a bore wall;
at 3e-3 kg all three run through at 2.5 ms, to MuJoCo's outcomes."""

_Z = [0.0, 0.0, 1.0]  # the plane's normal: every hinge turns about it


@dataclass
class Handles:
    """What a rollout reads and drives in a built plant."""

    plant: object
    planar: object  # the object's PlanarJoint (x, y, θ)
    pad_joints: list  # per pad its (x, y) PrismaticJoints, the pivot's world position
    pads_inst: object  # the pads' model instance: its desired-state port takes the controls
    pad_geoms: list
    obj_geoms: list


def object_inertia(p: SceneParams):
    """``(com (2,), (Ixx, Iyy, Izz))`` of the grasp block and the pegs at one uniform density
    (MuJoCo's ``density`` of the object's geoms), about the centre of mass, extruded by
    ``thickness`` along ``z``."""
    boxes = [(0.0, 0.0, p.grasp, p.grasp_height)]
    boxes += [
        (x, -0.5 * p.grasp_height - 0.5 * p.peg_length, p.peg_width, p.peg_length)
        for x in p.peg_offsets
    ]
    areas = np.array([w * h for _, _, w, h in boxes])
    masses = p.mass * areas / areas.sum()
    com = masses @ np.array([(x, y) for x, y, _, _ in boxes]) / p.mass
    ixx = iyy = izz = 0.0
    for mk, (x, y, w, h) in zip(masses, boxes, strict=True):
        dx, dy = x - com[0], y - com[1]
        ixx += mk * ((h**2 + p.thickness**2) / 12 + dy**2)
        iyy += mk * ((w**2 + p.thickness**2) / 12 + dx**2)
        izz += mk * ((w**2 + h**2) / 12 + dx**2 + dy**2)
    return com, (ixx, iyy, izz)


def fixture_boxes(scene: Scene):
    """The fixture's boxes in its frame (the bore entrance), read from the compiled MuJoCo
    model (:func:`mcexp.sim.scene._add_fixture`'s walls, chamfer slabs and floor, whose
    geometry comes from the scene's parameters): ``(name, x, y, angle, half_x, half_y)`` in
    the paper's plane (MuJoCo's ``x–z``, angles about ``−y``); and the ground's height."""
    model = copy.copy(scene.model)
    scene.set_fixture(model, scene.nominal_pose())
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    boxes = []
    for g in _fixture_geoms(model):
        if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_BOX:
            raise ValueError(f"fixture geom {model.geom(g).name!r} is not a box")
        x, _, y = data.geom_xpos[g]
        rot = data.geom_xmat[g].reshape(3, 3)
        half = model.geom_size[g]
        boxes.append((model.geom(g).name, x, y, math.atan2(rot[2, 0], rot[0, 0]), *half[[0, 2]]))
    return boxes, float(data.geom_xpos[model.geom("ground").id][2])


def _props(mu: float, compliant: bool, size: float) -> ProximityProperties:
    prop = ProximityProperties()
    AddContactMaterial(HUNT_CROSSLEY_DISSIPATION, None, CoulombFriction(mu, mu), prop)
    if compliant:
        AddCompliantHydroelasticProperties(size, HYDROELASTIC_MODULUS, prop)
    else:
        AddRigidHydroelasticProperties(size, prop)
    return prop


def _xy(x, y, angle=0.0) -> RigidTransform:
    """A pose in the plane: ``(x, y)`` and a turn by ``angle`` about ``z``."""
    return RigidTransform(RollPitchYaw(0.0, 0.0, angle), [x, y, 0.0])


def _add_object(plant, p: SceneParams):
    """The object on its planar joint: ``(joint, grasp geometry, peg geometries)``."""
    com, (ixx, iyy, izz) = object_inertia(p)
    unit = UnitInertia(ixx / p.mass, iyy / p.mass, izz / p.mass)
    inertia = SpatialInertia(
        p.mass, [com[0], com[1], 0.0], unit.ShiftFromCenterOfMass([-com[0], -com[1], 0.0])
    )
    body = plant.AddRigidBody("object", plant.AddModelInstance("object"), inertia)
    planar = plant.AddJoint(
        PlanarJoint("object_planar", plant.world_frame(), body.body_frame(), [0.0, 0.0, 0.0])
    )
    grasp = plant.RegisterCollisionGeometry(
        body,
        _xy(0, 0),
        Box(p.grasp, p.grasp_height, p.thickness),
        "grasp",
        _props(p.mu, True, p.grasp_height),
    )
    pegs = [
        plant.RegisterCollisionGeometry(
            body,
            _xy(x, -0.5 * p.grasp_height - 0.5 * p.peg_length),
            Box(p.peg_width, p.peg_length, p.thickness),
            f"peg{j}",
            _props(p.mu_hole, True, p.peg_width),
        )
        for j, x in enumerate(p.peg_offsets)
    ]
    return planar, grasp, pegs


def _add_pad(plant, scene: Scene, instance, k: int):
    """Pad ``k`` (1 on the left, 2 on the right): carriage ``x``, carriage ``y`` and the pad on
    its free hinge at the pivot; PD servos of gain ``k_c`` on both slides.  Returns
    ``((joint_x, joint_y), geometry)``."""
    p, m = scene.params, scene.model
    side = -1.0 if k == 1 else 1.0
    hinge = scene.qvel_index(f"pad{k}_theta")
    armature, hinge_damping = float(m.dof_armature[hinge]), float(m.dof_damping[hinge])
    carriage = SpatialInertia.SolidBoxWithMass(CARRIAGE_MASS, 0.01, 0.01, 0.01)
    cx = plant.AddRigidBody(f"pad{k}_carriage_x", instance, carriage)
    cy = plant.AddRigidBody(f"pad{k}_carriage_y", instance, carriage)
    t, h = p.pad_thickness, p.pad_height
    # The box about its centre (−side·t/2, 0), the hinge's armature added about z.
    central = RotationalInertia(
        p.pad_mass * (h**2 + p.thickness**2) / 12,
        p.pad_mass * (t**2 + p.thickness**2) / 12,
        p.pad_mass * (t**2 + h**2) / 12 + armature,
    )
    inertia = SpatialInertia.MakeFromCentralInertia(p.pad_mass, [-side * t / 2, 0, 0], central)
    pad = plant.AddRigidBody(f"pad{k}", instance, inertia)
    jx = plant.AddJoint(
        PrismaticJoint(f"pad{k}_x", plant.world_frame(), cx.body_frame(), [1, 0, 0])
    )
    jy = plant.AddJoint(PrismaticJoint(f"pad{k}_y", cx.body_frame(), cy.body_frame(), [0, 1, 0]))
    plant.AddJoint(
        RevoluteJoint(f"pad{k}_theta", cy.body_frame(), pad.body_frame(), _Z, hinge_damping)
    )
    for joint in (jx, jy):
        actuator = plant.AddJointActuator(joint.name(), joint)
        actuator.set_controller_gains(PdControllerGains(p=p.kc, d=p.damping))
    geometry = plant.RegisterCollisionGeometry(
        pad, _xy(-side * t / 2, 0), Box(t, h, p.thickness), f"pad{k}", _props(p.mu, False, t)
    )
    return (jx, jy), geometry


def _add_fixture(plant, scene: Scene, pose):
    """The fixture's boxes welded to the world at ``pose``, and the ground: ``(fixture
    geometries, ground geometry)``."""
    p, world = scene.params, plant.world_body()
    x_wf = _xy(*pose)
    boxes, ground_height = fixture_boxes(scene)
    fixture = [
        plant.RegisterCollisionGeometry(
            world,
            x_wf.multiply(_xy(x, y, a)),
            Box(2 * hx, 2 * hy, p.thickness),
            name,
            _props(p.mu_hole, False, min(hx, hy)),
        )
        for name, x, y, a, hx, hy in boxes
    ]
    ground = plant.RegisterCollisionGeometry(
        world,
        _xy(0.0, ground_height - 0.05),  # MuJoCo's ground plane as a slab's top face
        Box(2.0, 0.1, 1.0),
        "ground",
        _props(p.mu_hole, False, 0.05),
    )
    return fixture, ground


def _filter(scene_graph, pads, grasp, pegs, fixture, ground, with_hole: bool) -> None:
    """Who touches whom, as MuJoCo's contact bits say: the pads the grasp block, the fixture
    the pegs, the ground the object."""
    pad_set, peg_set, fixture_set = GeometrySet(pads), GeometrySet(pegs), GeometrySet(fixture)
    declaration = CollisionFilterDeclaration()
    declaration.ExcludeBetween(pad_set, peg_set)
    declaration.ExcludeBetween(pad_set, fixture_set)
    declaration.ExcludeBetween(pad_set, GeometrySet([ground]))
    declaration.ExcludeBetween(GeometrySet([grasp]), fixture_set)
    declaration.ExcludeWithin(pad_set)
    if not with_hole:
        declaration.ExcludeBetween(peg_set, fixture_set)
    scene_graph.collision_filter_manager().Apply(declaration)


def build_plant(scene: Scene, pose) -> tuple[object, Handles]:
    """``(diagram, handles)``: the discrete plant (SAP, hydroelastic with point fallback, the
    scene's timestep, gravity along ``−y``) of ``scene``'s parameters with the fixture at
    ``pose = (x, y, θ)``."""
    p = scene.params
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=p.timestep)
    plant.set_contact_model(ContactModel.kHydroelasticWithFallback)
    plant.set_discrete_contact_approximation(DiscreteContactApproximation.kSap)
    plant.mutable_gravity_field().set_gravity_vector([0.0, -p.gravity, 0.0])
    planar, grasp, pegs = _add_object(plant, p)
    pads_inst = plant.AddModelInstance("pads")
    plant.set_gravity_enabled(pads_inst, False)  # MuJoCo's gravcomp
    joints, pad_geoms = zip(*(_add_pad(plant, scene, pads_inst, k) for k in (1, 2)), strict=True)
    fixture, ground = _add_fixture(plant, scene, np.asarray(pose, dtype=float))
    plant.Finalize()
    _filter(scene_graph, list(pad_geoms), grasp, pegs, fixture, ground, p.with_hole)
    handles = Handles(
        plant=plant,
        planar=planar,
        pad_joints=list(joints),
        pads_inst=pads_inst,
        pad_geoms=list(pad_geoms),
        obj_geoms=[grasp, *pegs],
    )
    return builder.Build(), handles

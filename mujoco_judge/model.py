"""The MuJoCo scene of the judge, built with ``mujoco.MjSpec``: the welded hand and one free object.

The hand is converted from its URDF (`HandSpec.model_path`): MuJoCo's URDF reader keeps the
collision capsules and box, the joints with their limits and damping, and fuses the root link
(the palm) into the world at the origin, so X_WH = I as in the Drake station. Each joint gets a
position actuator with the Drake station's PD gains (`HandSpec.kp`, ``kd``: the URDF's
``drake:controller_gains``) and its effort limit. The hand never collides with itself (hand
geometries have contype 1, conaffinity 0; the object's the reverse). The object is one free body
``object`` whose frame is O (origin at the centre of mass): the asset's mass and I_OOo_O, and
each convex piece (OBJ in O) a collision mesh. Gravity is zero: the hold's weight is an applied
force (`mujoco_judge.rollout`).
"""

from __future__ import annotations

import mujoco
import numpy as np

from hand_models import HandSpec
from mujoco_judge.settings import JudgeSettings
from object_models import ObjectAsset

OBJECT_BODY = "object"
_HAND_CONTYPE, _OBJECT_CONTYPE = 1, 2
_ENUMS = {
    "integrator": {"euler": mujoco.mjtIntegrator.mjINT_EULER, "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
                   "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST},
    "solver": {"PGS": mujoco.mjtSolver.mjSOL_PGS, "CG": mujoco.mjtSolver.mjSOL_CG,
               "Newton": mujoco.mjtSolver.mjSOL_NEWTON},
    "cone": {"pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL, "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC},
}


def hand_spec(hand: HandSpec, settings: JudgeSettings) -> mujoco.MjSpec:
    """The hand alone as an MjSpec: converted from the URDF, actuated, with the judge's contact settings."""
    spec = mujoco.MjSpec.from_file(str(hand.model_path))
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.option.timestep = settings.time_step
    spec.option.integrator = _ENUMS["integrator"][settings.integrator]
    spec.option.solver = _ENUMS["solver"][settings.solver]
    spec.option.cone = _ENUMS["cone"][settings.cone]
    spec.option.iterations, spec.option.ls_iterations = settings.iterations, settings.ls_iterations
    spec.option.noslip_iterations = settings.noslip_iterations
    spec.option.impratio = settings.impratio
    spec.option.gravity = np.zeros(3)
    for geom in spec.geoms:
        _contact_geom(geom, settings, _HAND_CONTYPE, _OBJECT_CONTYPE)
    for name, kp, kd, effort in zip(hand.joint_names, hand.kp, hand.kd, hand.effort_limits):
        actuator = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        actuator.set_to_position(kp=float(kp), kv=float(kd))
        actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        actuator.forcerange = [-float(effort), float(effort)]
    return spec


def _contact_geom(geom, settings: JudgeSettings, contype: int, conaffinity: int) -> None:
    geom.contype, geom.conaffinity = contype, conaffinity
    geom.condim = settings.condim
    geom.friction = [settings.friction, settings.torsional_friction, settings.rolling_friction]
    geom.solref, geom.solimp = list(settings.solref), list(settings.solimp)


def scene_spec(hand: HandSpec, asset: ObjectAsset, settings: JudgeSettings) -> mujoco.MjSpec:
    """The hand (`hand_spec`) and the free object of ``asset``, its frame O the body frame."""
    spec = hand_spec(hand, settings)
    body = spec.worldbody.add_body(name=OBJECT_BODY)
    body.add_freejoint(name=OBJECT_BODY)
    body.explicitinertial = True
    body.mass, body.ipos = float(asset.mass), np.zeros(3)
    I_OOo_O = np.asarray(asset.I_OOo_O, dtype=float)
    body.fullinertia = [I_OOo_O[i, j] for i, j in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))]
    for k, piece in enumerate(asset.convex_piece_paths):
        spec.add_mesh(name=f"piece_{k:03d}", file=str(piece))
        geom = body.add_geom(name=f"piece_{k:03d}", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"piece_{k:03d}")
        _contact_geom(geom, settings, _OBJECT_CONTYPE, _HAND_CONTYPE)
    return spec


def compile_scene(hand: HandSpec, asset: ObjectAsset, settings: JudgeSettings) -> mujoco.MjModel:
    """The compiled scene; a model whose hand joints differ from the hand's is a ValueError."""
    try:
        model = scene_spec(hand, asset, settings).compile()
    except ValueError as error:
        raise ValueError(f"object '{asset.id}': MuJoCo cannot compile the scene: {error}") from None
    check_hand_joints(model, hand)
    return model


def hand_joint_names(model: mujoco.MjModel) -> list[str]:
    """The names of the model's hinge joints in qpos order."""
    hinges = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    return [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in sorted(hinges,
                                                                                  key=lambda j: model.jnt_qposadr[j])]


def check_hand_joints(model: mujoco.MjModel, hand: HandSpec) -> None:
    """The converted hand must have the hand model's joints, in its order and with its limits,
    and its actuators in that order."""
    names = hand_joint_names(model)
    if names != list(hand.joint_names):
        raise ValueError(f"hand model '{hand.model_path}': MuJoCo's joint order {names} differs from the hand "
                         f"model's {list(hand.joint_names)}")
    ranges = model.jnt_range[[model.joint(name).id for name in names]]
    if not np.allclose(ranges, np.stack([hand.lower, hand.upper], axis=1)):
        raise ValueError(f"hand model '{hand.model_path}': MuJoCo's joint limits differ from the hand model's")
    actuated = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, model.actuator_trnid[a, 0])
                for a in range(model.nu)]
    if actuated != names:
        raise ValueError(f"hand model '{hand.model_path}': MuJoCo's actuator order {actuated} differs from the "
                         f"joint order {names}")

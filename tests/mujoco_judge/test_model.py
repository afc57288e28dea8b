import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from mujoco_judge.model import OBJECT_BODY, compile_scene, hand_joint_names  # noqa: E402
from mujoco_judge.settings import load_settings  # noqa: E402


@pytest.fixture(scope="module")
def model(hand, can):
    return compile_scene(hand, can, load_settings())


def test_the_converted_hand_has_the_hand_models_joints_in_order_with_its_limits(model, hand):
    names = hand_joint_names(model)
    assert names == list(hand.joint_names) and len(names) == 20
    ranges = model.jnt_range[[model.joint(n).id for n in names]]
    assert np.array_equal(ranges[:, 0], hand.lower) and np.array_equal(ranges[:, 1], hand.upper)
    assert list(model.jnt_qposadr[[model.joint(n).id for n in names]]) == list(range(20))


def test_the_actuators_carry_the_drake_stations_gains_and_effort_limits(model, hand):
    assert np.array_equal(model.actuator_gainprm[:, 0], hand.kp)
    assert np.array_equal(-model.actuator_biasprm[:, 2], hand.kd)
    assert np.array_equal(model.actuator_forcerange[:, 1], hand.effort_limits)


def test_the_object_is_one_free_body_with_the_assets_mass_inertia_and_pieces(model, can):
    body = model.body(OBJECT_BODY)
    assert model.body_mass[body.id] == pytest.approx(can.mass)
    assert np.sort(model.body_inertia[body.id]) == pytest.approx(np.sort(np.linalg.eigvalsh(can.I_OOo_O)))
    assert np.array_equal(model.body_ipos[body.id], np.zeros(3))
    pieces = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body.id]
    assert len(pieces) == len(can.convex_piece_paths)
    assert model.jnt_type[model.joint(OBJECT_BODY).id] == mujoco.mjtJoint.mjJNT_FREE


def test_the_hand_never_collides_with_itself_only_with_the_object(model):
    body = model.body(OBJECT_BODY).id
    hand_geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] != body]
    object_geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body]

    def collide(a, b):
        contype, conaffinity = model.geom_contype, model.geom_conaffinity
        return bool(contype[a] & conaffinity[b] or contype[b] & conaffinity[a])

    assert not any(collide(a, b) for a in hand_geoms for b in hand_geoms)
    assert all(collide(a, b) for a in hand_geoms for b in object_geoms)
    assert model.opt.gravity.tolist() == [0.0, 0.0, 0.0]

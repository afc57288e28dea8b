import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix

from hand_models import HandSpec, rigid_transform_to_grasp
from object_models import DEFAULT_OBJECT_ID, ObjectLibrary


@pytest.fixture(scope="session")
def hand():
    return HandSpec.load()


@pytest.fixture(scope="session")
def can(asset_cache):
    return ObjectLibrary.default().load(DEFAULT_OBJECT_ID)


@pytest.fixture(scope="session")
def grasp_at(hand):
    """q(p_HO, R_HO) with the object at X_HO in the palm frame, the hand open (as in
    tests/diagrams/conftest.py: default R_HO puts the object's z axis along y_H)."""
    def make(p_HO, R_HO=RotationMatrix.MakeXRotation(-np.pi / 2)):
        return rigid_transform_to_grasp(RigidTransform(R_HO, p_HO).inverse(), hand.open_pose)
    return make


@pytest.fixture(scope="session")
def power_grasp(hand, can, grasp_at):
    """The power grasp of tests/diagrams/conftest.py: the can across the palm, 4 cm toward the
    finger bases, 7 mm above the palmar face."""
    return grasp_at([0.04, 0.0, _palm_to_can_axis(hand, can) + 0.007])


@pytest.fixture(scope="session")
def deep_power_grasp(hand, can, grasp_at):
    """The same power grasp 6 cm toward the finger bases: it holds in MuJoCo with about 1.2 mm
    (and in Drake with 4.6 mm on the machine that chose it)."""
    return grasp_at([0.06, 0.0, _palm_to_can_axis(hand, can) + 0.007])


def _palm_to_can_axis(hand, can) -> float:
    """The height above the palm frame at which the can, lying on it, touches the palmar face."""
    (_, _, palm_size), = hand.collision_primitives()[hand.palm_link]
    return palm_size[2] / 2 + np.ptp(can.trimesh().bounds[:, 0]) / 2

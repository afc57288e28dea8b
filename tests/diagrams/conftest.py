import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix

from diagrams.protocol.rollout import RolloutRunner
from hand_models import HandSpec, rigid_transform_to_grasp
from object_models import DEFAULT_OBJECT_ID, ObjectLibrary


@pytest.fixture(scope="session")
def hand():
    return HandSpec.load()


@pytest.fixture(scope="session")
def can(asset_cache):
    return ObjectLibrary.default().load(DEFAULT_OBJECT_ID)


@pytest.fixture(scope="session")
def can_runner(hand, can):
    return RolloutRunner(hand, can)


@pytest.fixture(scope="session")
def grasp_at(hand):
    """q(p_HO, R_HO) with the object at X_HO in the palm frame, the hand open
    (default R_HO: the object's z axis along y_H, across the palm)."""
    def make(p_HO, R_HO=RotationMatrix.MakeXRotation(-np.pi / 2)):
        return rigid_transform_to_grasp(RigidTransform(R_HO, p_HO).inverse(), hand.open_pose)
    return make


@pytest.fixture(scope="session")
def power_grasp(hand, can, grasp_at):
    """The can lying across the palm near the finger bases (4 cm toward them from the palm's
    centre), 7 mm above the palmar face. It holds with about 5 mm of displacement, a quarter of
    the bound, under every perturbation of `StabilityConfig()` (test_stability.py asserts it),
    so its outcome does not depend on the machine. (At 3 cm and 1 cm above the palm it held
    with 7.8 mm on one CPU and dropped with 22.3 mm on another.)"""
    (_, _, palm_size), = hand.collision_primitives()[hand.palm_link]
    radius = np.ptp(can.trimesh().bounds[:, 0]) / 2
    return grasp_at([0.04, 0.0, palm_size[2] / 2 + radius + 0.007])

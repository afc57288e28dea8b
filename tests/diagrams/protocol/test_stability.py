"""diagrams/protocol/stability.py: perturbed starts are tiny and within the limits, and the test
suite's fixture grasps keep their outcome under them (so no test depends on the CPU)."""

import numpy as np
import pytest

from diagrams.protocol.outcome import DROPPED, SUCCESS
from diagrams.protocol.stability import StabilityConfig, outcome_stability, perturbed_grasps
from hand_models import grasp_to_rigid_transform


def test_perturbed_starts_move_the_palm_and_joints_by_the_configured_scale(hand, power_grasp):
    config = StabilityConfig()
    grasps = perturbed_grasps(power_grasp, hand.lower, hand.upper, config)
    assert grasps.shape == (config.count, 29)
    X_OH, theta = grasp_to_rigid_transform(power_grasp)
    for q in grasps:
        X_OH_moved, theta_moved = grasp_to_rigid_transform(q)
        assert np.linalg.norm(X_OH_moved.translation() - X_OH.translation()) == pytest.approx(config.position)
        turned = X_OH.rotation().inverse() @ X_OH_moved.rotation()
        assert turned.ToAngleAxis().angle() == pytest.approx(config.angle, rel=1e-6)
        assert 0 < np.abs(theta_moved - theta).max() <= config.joint + 1e-12
        assert np.all(theta_moved >= hand.lower) and np.all(theta_moved <= hand.upper)
    assert len({q.tobytes() for q in grasps}) == config.count
    assert np.array_equal(grasps, perturbed_grasps(power_grasp, hand.lower, hand.upper, config))


def test_a_config_without_scale_is_refused():
    with pytest.raises(ValueError, match="position"):
        StabilityConfig(position=0.0)
    with pytest.raises(ValueError, match="count"):
        StabilityConfig(count=0)


def test_the_power_grasp_fixture_holds_with_margin_under_every_perturbation(can_runner, power_grasp, can_runner_bound):
    stability = outcome_stability(can_runner, power_grasp)
    assert stability.reason == SUCCESS and stability.stable, stability
    assert max(stability.displacement, *stability.perturbed_displacements) < can_runner_bound / 2, stability


def test_the_far_grasp_fixture_drops_under_every_perturbation(can_runner, grasp_at):
    stability = outcome_stability(can_runner, grasp_at([0.0, 0.0, 0.25]), StabilityConfig(count=3))
    assert stability.reason == DROPPED and stability.stable, stability


@pytest.fixture
def can_runner_bound(can_runner):
    return can_runner.config.protocol.success_displacement

"""Physics sanity of the station under protocol v1; every test here can fail."""

import numpy as np
import pytest

from diagrams.protocol.closer import HandCloser
from diagrams.protocol.outcome import DROPPED, INVALID, PENETRATION, SUCCESS
from diagrams.protocol.rollout import RolloutRunner


def test_power_grasp_around_can_holds(can_runner, power_grasp):
    result = can_runner.run(power_grasp)
    assert result.outcome.reason == SUCCESS, result.outcome
    assert result.outcome.displacement <= 0.02
    assert result.penetration == 0.0


def test_power_grasp_makes_contact_while_closing(hand, can, power_grasp):
    runner = RolloutRunner(hand, can, verification=True)
    settled = runner.verify(power_grasp)
    progress = runner.closer.progress(runner.closer.GetMyContextFromRoot(runner.context))
    assert np.isfinite(progress.first_contact)
    flexion = hand.is_flexion
    assert np.all(settled.theta[flexion] > hand.open_pose[flexion] + 0.1)


def test_untouched_object_falls(can_runner, grasp_at):
    far_away = grasp_at([0.0, 0.0, 0.25])
    result = can_runner.run(far_away)
    assert result.outcome.reason == DROPPED
    # Free fall under m*g for the 2 s hold: 0.5 * 9.81 * 2^2 = 19.6 m.
    assert result.outcome.displacement == pytest.approx(0.5 * 9.81 * 2.0**2, rel=0.02)


def test_same_grasp_twice_gives_same_outcome(hand, can, can_runner, power_grasp):
    first = can_runner.run(power_grasp)
    again = can_runner.run(power_grasp)
    fresh = RolloutRunner(hand, can).run(power_grasp)
    assert first.outcome == again.outcome == fresh.outcome


def test_penetrating_grasp_fails_precheck_without_simulation(can_runner, grasp_at):
    inside = grasp_at([0.0, 0.0, 0.0])
    result = can_runner.run(inside)
    assert result.outcome.reason == PENETRATION
    assert result.penetration > 0.005
    assert np.isnan(result.closed_at)


def test_joint_angles_outside_limits_are_invalid(hand, can_runner, power_grasp):
    q = power_grasp.copy()
    q[9 + 5] = hand.upper[5] + 0.01
    result = can_runner.run(q)
    assert result.outcome.reason == INVALID
    assert hand.joint_names[5] in result.outcome.detail


def test_disturbance_test_runs_all_six_directions_after_a_successful_hold(can_runner, power_grasp):
    result = can_runner.run(power_grasp, disturbance=True)
    assert result.outcome.success
    assert set(result.disturbance) == {"-z", "+z", "+x", "-x", "+y", "-y"}
    assert result.disturbance["-z"] == SUCCESS
    assert result.robust == all(reason == SUCCESS for reason in result.disturbance.values())


def test_failed_grasp_is_not_robust_and_skips_the_other_directions(can_runner, grasp_at):
    result = can_runner.run(grasp_at([0.0, 0.0, 0.25]), disturbance=True)
    assert result.robust is False and result.disturbance == {"-z": DROPPED}


def test_wrong_length_grasp_is_rejected(can_runner, power_grasp):
    with pytest.raises(ValueError, match="expected 29 values, got 28"):
        can_runner.run(power_grasp[:-1])


def test_verification_mode_has_no_outcome_and_cannot_hold(hand, can, power_grasp):
    runner = RolloutRunner(hand, can, verification=True)
    assert not runner.diagram.HasOutputPort("grasp.outcome")
    assert not runner.diagram.HasInputPort("hold.direction_W")
    with pytest.raises(RuntimeError, match="verification mode"):
        runner.run(power_grasp)
    settled = runner.verify(power_grasp)
    assert settled.X_WO is not None and np.isfinite(settled.closed_at)


def test_simulation_that_raises_is_recorded_as_sim_error(can_runner, power_grasp, monkeypatch):
    def explode(*args):
        raise RuntimeError("solver failed to converge")
    monkeypatch.setattr(HandCloser, "_advance_close", explode)
    result = can_runner.run(power_grasp)
    assert result.outcome.reason == "sim_error" and "converge" in result.outcome.detail


def test_verification_without_the_pre_check_closes_wherever_it_is_told(hand, can, grasp_at, power_grasp):
    runner = RolloutRunner(hand, can, verification=True)
    inside = grasp_at([0.0, 0.0, 0.0])  # the model's pre-check refuses it (above)
    assert runner.verify(inside).precheck_failure == PENETRATION
    settled = runner.verify(inside, precheck=False)  # as a real hand: it closes, nothing reads the model
    assert settled.precheck_failure is None and np.isnan(settled.penetration) and np.isfinite(settled.closed_at)
    q = power_grasp.copy()
    q[9 + 5] = hand.upper[5] + 0.01
    assert runner.verify(q, precheck=False).precheck_failure == INVALID  # the hand's own limits still hold

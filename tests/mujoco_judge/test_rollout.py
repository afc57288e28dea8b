import pytest

pytest.importorskip("mujoco")

from diagrams.protocol.outcome import DISTURBANCE_DIRECTIONS_O, DROPPED, INVALID, PENETRATION, SUCCESS  # noqa: E402
from diagrams.protocol.stability import StabilityConfig, perturbed_grasps  # noqa: E402
from mujoco_judge.rollout import MujocoRollout  # noqa: E402
from mujoco_judge.stored import judge_stored  # noqa: E402


@pytest.fixture(scope="module")
def rollout(hand, can):
    return MujocoRollout(hand, can)


def test_a_grasp_far_from_the_object_drops(rollout, grasp_at):
    judged = rollout.run(grasp_at([0.04, 0.0, 0.25]))
    assert judged.reason == DROPPED and not judged.success
    # 2 s of free fall under the weight: g t^2 / 2
    assert judged.displacement == pytest.approx(0.5 * 9.81 * 2.0 ** 2, rel=0.02)
    assert judged.penetration == 0.0 and judged.cpu_s > 0


def perturbed_outcomes(rollout, hand, q):
    """The outcomes of q and of its 8 perturbed starts (`StabilityConfig()`: 0.5 mm, 5 mrad)."""
    return [rollout.run(p) for p in [q, *perturbed_grasps(q, hand.lower, hand.upper, StabilityConfig())]]


def test_the_suites_power_grasp_is_thrown_out_of_the_hand_on_every_perturbed_start(rollout, hand, power_grasp):
    """Protocol v1 holds it (tests/diagrams); in MuJoCo the thumb pushes the can out along the
    palm while closing with gravity off, on every perturbed start and metres beyond the bound,
    so the outcome is far from a bifurcation: an engine difference, not a CPU's rounding."""
    judged = perturbed_outcomes(rollout, hand, power_grasp)
    assert [j.reason for j in judged] == [DROPPED] * len(judged)
    assert min(j.displacement for j in judged) > 1.0


def test_the_deep_power_grasp_holds_with_margin_on_every_perturbed_start(rollout, hand, deep_power_grasp):
    judged = perturbed_outcomes(rollout, hand, deep_power_grasp)
    assert [j.reason for j in judged] == [SUCCESS] * len(judged)
    assert max(j.displacement for j in judged) < 0.02 / 4


def test_the_disturbance_test_holds_along_the_six_directions_of_o(rollout, deep_power_grasp):
    judged = rollout.run(deep_power_grasp, disturbance=True)
    assert judged.disturbance == {name: SUCCESS for name in DISTURBANCE_DIRECTIONS_O} and judged.robust
    assert rollout.run(deep_power_grasp).displacement == judged.displacement  # the main hold is the same


def test_the_precheck_fails_joints_outside_their_limits_and_deep_overlaps(rollout, hand, grasp_at):
    beyond = grasp_at([0.04, 0.0, 0.25])
    beyond[9] = hand.upper[0] + 0.01
    assert rollout.run(beyond).reason == INVALID
    inside = rollout.run(grasp_at([0.0, 0.0, 0.0]))
    assert inside.reason == PENETRATION and inside.penetration > 0.005


def test_a_stored_grasp_never_simulated_is_not_judged_again(hand, can, grasp_at):
    record = {"q": list(grasp_at([0.04, 0.0, 0.25])), "reason": PENETRATION, "grasp_index": 3}
    with pytest.raises(ValueError, match=r"object 'procedural/can_00': grasps \[3\] were never simulated"):
        judge_stored(hand, can, [record], None)
    judged, = judge_stored(hand, can, [{**record, "reason": DROPPED}], MujocoRollout(hand, can).settings)
    assert judged["mujoco_reason"] == DROPPED and judged["mujoco_success"] is False

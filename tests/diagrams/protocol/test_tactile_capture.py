"""The tactile sensors observe and never act: decoupling, consistency with Drake's contacts,
and the capture of settled signatures and time series by the runner."""

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator

from diagrams.protocol.rollout import RolloutRunner
from diagrams.station.config import load_station_config
from diagrams.station.station import MakeGraspStation, SetGraspInitialState
from hand_models import grasp_to_rigid_transform, rigid_transform_to_grasp
from hand_models.tactile_layout import TactileLayout
from object_models.sdf import signed_distance

CONTACT_FORCE_THRESHOLD = 0.05  # N


@pytest.fixture(scope="module")
def recorded(hand, can, power_grasp):
    """The power grasp with sensors read every step, and with them read by the closer alone."""
    step = RolloutRunner(hand, can).config.plant.time_step
    with_sensors = RolloutRunner(hand, can, record_period=step).run(power_grasp)
    unread = RolloutRunner(hand, can).run(power_grasp)
    return with_sensors, unread


def test_reading_the_sensors_does_not_change_the_grasp(recorded):
    with_sensors, unread = recorded
    assert with_sensors.outcome == unread.outcome and with_sensors.closed_at == unread.closed_at
    assert with_sensors.series.pressure.any(), "the sensors were read and felt the grasp"


def test_sensors_do_not_change_the_physics(hand, can, power_grasp):
    """The same commands to a station with and without sensors: bit-identical states."""
    states = []
    for tactile in (True, False):
        station = MakeGraspStation(load_station_config(), hand, can, tactile=tactile)
        simulator = Simulator(station)
        context = simulator.get_mutable_context()
        X_OH, theta = grasp_to_rigid_transform(power_grasp)
        SetGraspInitialState(station, context, X_OH, theta)
        target = np.clip(theta + 3.0 * hand.closing_direction, hand.lower, hand.upper)  # fully closed
        station.GetInputPort("hand.desired_state").FixValue(context, np.concatenate([target, np.zeros(len(theta))]))
        station.GetInputPort("object.applied_force").FixValue(context, [])
        if tactile:
            station.GetOutputPort("hand.tactile_pressure").Eval(context)
        simulator.AdvanceTo(0.4)
        states.append(station.GetOutputPort("hand.state").Eval(context).copy())
        if tactile:
            assert station.GetOutputPort("hand.tactile_pressure").Eval(context).any()
    np.testing.assert_array_equal(states[0], states[1])


def test_links_pressed_on_their_sensed_side_feel_pressure(hand, can, power_grasp):
    """Every contact above a threshold on the palmar (+z) side of a tactile link, where its
    taxels are, shows as pressure on that link."""
    runner = RolloutRunner(hand, can, verification=True)
    runner.verify(power_grasp)
    reading = runner.signature(runner.context).reading
    contacts = runner.diagram.GetOutputPort("contact_results").Eval(runner.context)
    X_WB = runner.diagram.GetOutputPort("body_poses").Eval(runner.context)
    rows = {int(runner.plant.GetBodyByName(link).index()): i for i, link in enumerate(hand.tactile_links)}
    checked = 0
    for k in range(contacts.num_point_pair_contacts()):
        info = contacts.point_pair_contact_info(k)
        if np.linalg.norm(info.contact_force()) < CONTACT_FORCE_THRESHOLD:
            continue
        for body in (int(info.bodyA_index()), int(info.bodyB_index())):
            if body in rows and (X_WB[body].inverse() @ info.contact_point())[2] >= 0:
                link = hand.tactile_links[rows[body]]
                assert reading.pressure_grids[rows[body]].max() > 0, f"{link} is pressed but reads nothing"
                checked += 1
    assert checked >= 3
    # Links whose every taxel is farther than the skin (plus the grid's error) read exactly 0.
    layout, config = TactileLayout.from_hand(hand), runner.config.tactile
    X_OW = runner.diagram.GetOutputPort("object.pose").Eval(runner.context).inverse()
    quiet = 0
    for i, link in enumerate(hand.tactile_links):
        X_OL = (X_OW @ X_WB[int(runner.plant.GetBodyByName(link).index())]).GetAsMatrix4()
        p_OT = layout.links[i].p_LT.reshape(-1, 3) @ X_OL[:3, :3].T + X_OL[:3, 3]
        if signed_distance(can.trimesh(), p_OT).min() > config.skin_thickness + 0.002:
            assert not reading.pressure_grids[i].any(), f"{link} is away from the object but reads pressure"
            quiet += 1
    assert quiet >= 3


def test_links_farther_than_the_skin_read_exactly_zero(hand, can):
    runner = RolloutRunner(hand, can, verification=True)
    runner.precheck(rigid_transform_to_grasp(RigidTransform([0.0, 0.0, -0.3]), hand.open_pose))
    far = runner.signature(runner.context)
    assert not far.reading.pressure.any() and not far.contact_wrenches.any()


def test_verification_returns_the_settled_signature(hand, can, power_grasp, recorded):
    settled = RolloutRunner(hand, can, verification=True).verify(power_grasp)
    np.testing.assert_array_equal(settled.signature.reading.pressure, recorded[0].signature.reading.pressure)
    np.testing.assert_array_equal(settled.signature.contact_wrenches, recorded[0].signature.contact_wrenches)

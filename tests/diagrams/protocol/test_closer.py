"""diagrams/protocol/closer.py: the closer decides from joint state and taxel pressures only."""

import numpy as np

from diagrams.protocol.closer import HandCloser, Phase
from diagrams.protocol.rollout import RolloutRunner
from diagrams.station.config import load_station_config


def test_closer_reads_only_what_a_real_hand_reports(hand):
    closer = HandCloser(hand, load_station_config().protocol, num_taxels=424)
    inputs = [closer.get_input_port(i).get_name() for i in range(closer.num_input_ports())]
    assert inputs == ["hand.preshape", "hand.state", "hand.tactile_pressure"]
    outputs = [closer.get_output_port(i).get_name() for i in range(closer.num_output_ports())]
    assert outputs == ["hand.desired_state", "closer.status"]


def test_no_contact_in_free_motion_closes_at_the_time_limit(hand, can, grasp_at):
    """The PD lags its ramp by about 0.12 rad in free motion: that is not a contact."""
    runner = RolloutRunner(hand, can, verification=True)
    settled = runner.verify(grasp_at([0.0, 0.0, 0.25]))
    progress = runner.closer.progress(runner.closer.GetMyContextFromRoot(runner.context))
    protocol = runner.config.protocol
    assert np.isnan(progress.first_contact) and progress.phase == Phase.CLOSED
    assert settled.closed_at == np.float64(protocol.settle_duration + protocol.close_max_duration)


def test_without_tactile_sensors_a_blocked_joint_is_the_contact(hand, can, power_grasp):
    with_skin = RolloutRunner(hand, can, verification=True)
    without = RolloutRunner(hand, can, verification=True, tactile=False)
    for runner in (with_skin, without):
        runner.verify(power_grasp)
    contact = {name: runner.closer.progress(runner.closer.GetMyContextFromRoot(runner.context)).first_contact
               for name, runner in (("skin", with_skin), ("none", without))}
    assert np.isfinite(contact["none"]) and contact["skin"] < contact["none"]

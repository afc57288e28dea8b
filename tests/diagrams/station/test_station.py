"""diagrams/station/station.py: the station's ports, in simulation."""

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from diagrams.station.config import DEFAULT_STATION_YAML, load_station_config, station_config_from_yaml
from diagrams.station.station import MakeGraspStation, object_mass

SIMULATION_ONLY = ("object.applied_force", "object.pose", "object.state", "contact_results", "body_poses",
                   "query_object")


@pytest.fixture(scope="module")
def station(hand, can):
    return MakeGraspStation(load_station_config(), hand, can)


def names(ports):
    return [port.get_name() for port in ports]


def test_hand_ports_and_simulation_only_ports(station):
    inputs = names(station.get_input_port(i) for i in range(station.num_input_ports()))
    outputs = names(station.get_output_port(i) for i in range(station.num_output_ports()))
    assert inputs == ["hand.desired_state", "object.applied_force"]
    assert {"hand.state", "hand.tactile", "hand.tactile_pressure", "hand.contact_wrenches"} <= set(outputs)
    assert station.GetInputPort("hand.desired_state").size() == 40
    assert station.GetOutputPort("hand.tactile_pressure").size() == 424
    assert station.GetOutputPort("hand.contact_wrenches").size() == 96
    for name in SIMULATION_ONLY:
        assert f"{name} (simulation only)" in MakeGraspStation.__doc__


def test_pressure_vector_is_the_reading(hand, can_runner, power_grasp):
    can_runner.run(power_grasp)
    context = can_runner.settled_context
    reading = can_runner.diagram.GetOutputPort("hand.tactile").Eval(context)
    pressure = can_runner.diagram.GetOutputPort("hand.tactile_pressure").Eval(context)
    assert pressure.max() > 0  # the same values, from the grid in numpy rather than torch: equal to rounding
    np.testing.assert_allclose(pressure, reading.pressure, rtol=0, atol=1e-12)


def test_a_port_connected_with_the_wrong_size_is_named(station):
    builder = DiagramBuilder()
    added = builder.AddSystem(station)
    source = builder.AddSystem(ConstantVectorSource(np.zeros(20)))
    with pytest.raises(RuntimeError, match="hand.desired_state"):
        builder.Connect(source.get_output_port(), added.GetInputPort("hand.desired_state"))


def test_a_hand_over_lcm_needs_the_hardware_station(hand, can):
    config = station_config_from_yaml("hand_driver: !LcmHandDriver {}\n")
    with pytest.raises(ValueError, match="hardware=True"):
        MakeGraspStation(config, hand, can)
    with pytest.raises(ValueError, match="needs the object's asset"):
        MakeGraspStation(load_station_config(), hand, None)


def test_a_stress_mass_model_sets_the_object_mass_and_scales_its_inertia(hand, can, station):
    heavy = MakeGraspStation(load_station_config(DEFAULT_STATION_YAML.with_name("stress_heavy.yaml")), hand, can)
    expected = float(np.clip(1000.0 * can.volume, 0.02, 1.0))
    assert object_mass(station) == can.mass and object_mass(heavy) == pytest.approx(expected, rel=1e-12)
    assert expected != can.mass
    inertias = [s.GetSubsystemByName("plant").GetBodyByName("object").default_rotational_inertia().CopyToFullMatrix3()
                for s in (station, heavy)]
    np.testing.assert_allclose(inertias[0], can.I_OOo_O, rtol=1e-12)
    np.testing.assert_allclose(inertias[1], np.asarray(can.I_OOo_O) * expected / can.mass, rtol=1e-12)

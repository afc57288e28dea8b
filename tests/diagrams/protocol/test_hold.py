"""diagrams/protocol/hold.py: the hold on the station alone gives the protocol diagram's outcomes,
and a proved drop ends early with the displacement of the full simulation."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus

from diagrams.protocol.diagram import MakeProtocolDiagram
from diagrams.protocol.hold import hand_ball_W
from diagrams.protocol.outcome import DROPPED, SUCCESS
from diagrams.protocol.rollout import DISTURBANCE_DIRECTIONS_O, RolloutRunner
from diagrams.station.config import load_station_config
from diagrams.station.station import SetGraspInitialState
from hand_models import grasp_to_rigid_transform


def protocol_diagram_outcome(hand, asset, q):
    """The judge's verdict with the whole protocol diagram simulated to it (the reference)."""
    diagram = MakeProtocolDiagram(load_station_config(), hand, asset)
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    station = diagram.GetSubsystemByName("station")
    X_OH, theta = grasp_to_rigid_transform(q)
    SetGraspInitialState(station, station.GetMyMutableContextFromRoot(context), X_OH, theta)
    diagram.GetInputPort("hand.preshape").FixValue(context, theta)
    diagram.GetInputPort("hold.direction_W").FixValue(
        context, X_OH.inverse().rotation().matrix() @ np.array(DISTURBANCE_DIRECTIONS_O["-z"]))
    outcome = diagram.GetOutputPort("grasp.outcome")
    simulator.set_monitor(lambda c: EventStatus.ReachedTermination(diagram, "judged")
                          if outcome.Eval(c).reason != "pending" else EventStatus.Succeeded())
    simulator.AdvanceTo(5.0)
    return outcome.Eval(context)


@pytest.mark.parametrize("grasp", ["power", "far"])
def test_station_hold_gives_the_protocol_diagrams_outcome(hand, can, can_runner, power_grasp, grasp_at, grasp):
    q = power_grasp if grasp == "power" else grasp_at([0.0, 0.0, 0.25])
    expected = protocol_diagram_outcome(hand, can, q)
    found = can_runner.run(q).outcome
    assert found.reason == expected.reason == (SUCCESS if grasp == "power" else DROPPED)
    assert found.displacement == pytest.approx(expected.displacement, rel=1e-12, abs=1e-15)


def test_a_proved_drop_ends_early_with_the_full_simulations_displacement(hand, can, grasp_at):
    q = grasp_at([0.0, 0.0, 0.25])
    runner = RolloutRunner(hand, can)
    early = runner.run(q).outcome
    runner.hold.prove_drops = False
    full = runner.run(q).outcome
    assert early.reason == full.reason == DROPPED
    assert early.displacement == pytest.approx(full.displacement, rel=1e-12)
    assert early.displacement > 19.0  # 2 s of free fall


def test_hand_ball_holds_every_hand_geometry_in_any_configuration(hand, can_runner):
    plant, scene_graph = can_runner.plant, can_runner.station.GetSubsystemByName("scene_graph")
    context = plant.CreateDefaultContext()
    c_W, radius = hand_ball_W(plant, scene_graph, context)
    station_context = can_runner.station.CreateDefaultContext()
    plant_context = can_runner.station.GetMutableSubsystemContext(plant, station_context)
    inspector = scene_graph.model_inspector()
    hand_instance = plant.GetModelInstanceByName("hand")
    rng = np.random.default_rng(0)
    farthest = 0.0
    for _ in range(50):
        plant.SetPositions(plant_context, hand_instance, rng.uniform(hand.lower, hand.upper))
        query = can_runner.station.GetOutputPort("query_object").Eval(station_context)
        for body in plant.GetBodyIndices(hand_instance):
            for geometry in plant.GetCollisionGeometriesForBody(plant.get_body(body)):
                X_WG = query.GetPoseInWorld(geometry)
                vertices = _box_corners(inspector.GetShape(geometry))
                farthest = max(farthest, np.linalg.norm(X_WG.multiply(vertices.T).T - c_W, axis=1).max())
    assert farthest <= radius
    assert farthest > 0.7 * radius  # a bound, but not a loose one


def _box_corners(shape) -> np.ndarray:
    """Points of a hand primitive far from its centre: a box's corners, a capsule's or
    cylinder's end caps along z (at radius 0, plus the radius along x)."""
    if hasattr(shape, "size"):
        half = np.asarray(shape.size()) / 2
        return np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    half, r = shape.length() / 2, shape.radius()
    return np.array([[0, 0, half + r], [0, 0, -half - r], [r, 0, half], [-r, 0, -half]])

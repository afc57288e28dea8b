"""diagrams/protocol/hold.py: the hold on the station alone gives the protocol diagram's outcomes,
a proved drop ends early with the displacement of the full simulation, and a drop says when
contact was lost (without changing any step)."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus

from diagrams.protocol.diagram import MakeProtocolDiagram
from diagrams.protocol.hold import hand_ball_W
from diagrams.protocol.hold_load import hold_force
from diagrams.protocol.judge import object_in_contact
from diagrams.protocol.outcome import DISTURBANCE_DIRECTIONS_O, DROPPED, SUCCESS
from diagrams.protocol.rollout import RolloutRunner
from diagrams.station.config import load_station_config
from diagrams.station.station import SetGraspInitialState
from hand_models import grasp_to_rigid_transform
from object_models import ObjectLibrary

# A palm-diffusion grasp of procedural/bottle_00 that closes on the bottle, lets it slide and
# loses it about 0.2 s into the hold. A drop under every perturbation of its start that
# `diagrams.protocol.stability` tries (contact lost 0.13-0.22 s in, 37-72 mm of displacement
# then), so these tests do not sit on a bifurcation.
BOTTLE_DROP = np.array([
    -0.061305541545152664, 0.02470402978360653, 0.004865067545324564, 0.1358432173728943, -0.974657416343689,
    0.17773400247097015, -0.0094658387824893, -0.18066559731960297, -0.9834989905357361, 0.8205601572990417,
    0.21483378112316132, 0.37579530477523804, 0.14643625915050507, -0.09440290927886963, 0.3354904055595398,
    0.12174355238676071, 0.23292990028858185, 0.3499999940395355, 0.6804775595664978, 0.6660507321357727,
    0.744749903678894, 0.2600456774234772, 0.41387543082237244, 0.9007502794265747, 0.994194507598877,
    0.10846271365880966, 0.5979039072990417, 0.43579211831092834, 0.41808268427848816])


@pytest.fixture(scope="module")
def bottle():
    return ObjectLibrary.default().load("procedural/bottle_00")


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


def test_a_drop_says_when_contact_was_lost_and_the_displacement_then(hand, bottle):
    protocol = load_station_config().protocol
    outcome = RolloutRunner(hand, bottle).run(BOTTLE_DROP).outcome
    assert outcome.reason == DROPPED
    assert 0.05 < outcome.lost_at < 0.5 * protocol.hold_duration
    assert protocol.success_displacement < outcome.displacement_at_loss < 0.5 < outcome.displacement
    assert outcome.detail == (f"contact lost {outcome.lost_at:.3f} s into the hold (displacement "
                              f"{1e3 * outcome.displacement_at_loss:.1f} mm then; {outcome.displacement:.1f} m "
                              f"after the 2 s hold)")
    # The protocol diagram's judge notes contact at its own updates (the control period): the
    # same drop, the same displacement, contact lost at most one of its periods earlier.
    judged = protocol_diagram_outcome(hand, bottle, BOTTLE_DROP)
    assert judged.reason == DROPPED and judged.displacement == pytest.approx(outcome.displacement, rel=1e-12)
    assert outcome.lost_at - protocol.control_period < judged.lost_at <= outcome.lost_at + 1e-12
    assert judged.detail.startswith(f"contact lost {judged.lost_at:.3f} s into the hold")


def test_a_drop_never_touched_in_the_hold_says_so(can_runner, grasp_at):
    outcome = can_runner.run(grasp_at([0.0, 0.0, 0.25])).outcome
    assert outcome.reason == DROPPED and outcome.lost_at == 0.0 and outcome.displacement_at_loss == 0.0
    assert outcome.detail == (f"no hand contact from the start of the hold ({outcome.displacement:.1f} m after the "
                              f"2 s hold)")


def step_by_step_hold(runner):
    """The hold of the grasp ``runner`` ran last, simulated again from its settled context one
    plant step at a time, reading the contact results after every step: (the displacement at
    the end of the hold, (hold time, displacement) of the last state in contact or None)."""
    settled, station, plant = runner.settled_context, runner.station, runner.plant
    closer_context = runner.closer.GetMyContextFromRoot(settled)
    progress = runner.closer.progress(closer_context)
    p_WO_start = runner.judge.hold_start(runner.judge.GetMyContextFromRoot(settled))
    body = plant.GetBodyByName("object")
    simulator = Simulator(station)
    context = simulator.get_mutable_context()
    context.SetTimeStateAndParametersFrom(station.GetMyContextFromRoot(settled))
    station.GetInputPort("hand.desired_state").FixValue(
        context, runner.closer.GetOutputPort("hand.desired_state").Eval(closer_context))
    station.GetInputPort("object.applied_force").FixValue(context, hold_force(
        body.index(), runner.load.weight, runner._R_WO0 @ np.array(DISTURBANCE_DIRECTIONS_O["-z"])))
    simulator.Initialize()
    plant_context = station.GetSubsystemContext(plant, context)
    h, t0 = plant.time_step(), context.get_time()
    hold_start = progress.start + progress.closed_at
    steps = round((hold_start + runner.config.protocol.hold_duration - t0) / h)
    last = None
    for k in range(steps + 1):
        if k:
            simulator.AdvanceTo(t0 + (k - 0.5) * h)
        p_WO = plant.EvalBodyPoseInWorld(plant_context, body).translation()
        if object_in_contact(station.GetOutputPort("contact_results").Eval(context), body.index()):
            last = (t0 + k * h - hold_start, float(np.linalg.norm(p_WO - p_WO_start)))
    return float(np.linalg.norm(p_WO - p_WO_start)), last


@pytest.mark.parametrize("grasp, prove_drops", [("power", True), ("bottle", True), ("bottle", False)])
def test_a_drop_finds_its_last_contact_to_the_step_and_changes_no_step(hand, can_runner, power_grasp, bottle,
                                                                        grasp, prove_drops):
    """Against a hold simulated one step at a time that reads the contacts after every step:
    the same displacement, bit for bit (a full hold; a proved drop: to 1e-12, its closed
    form), and for a drop the same last contact."""
    runner = can_runner if grasp == "power" else RolloutRunner(hand, bottle)
    runner.hold.prove_drops = prove_drops
    try:
        outcome = runner.run(power_grasp if grasp == "power" else BOTTLE_DROP).outcome
    finally:
        runner.hold.prove_drops = True
    displacement, last = step_by_step_hold(runner)
    if prove_drops and grasp == "bottle":
        assert outcome.displacement == pytest.approx(displacement, rel=1e-12)
    else:
        assert outcome.displacement == displacement
    if grasp == "bottle":
        assert outcome.reason == DROPPED and last is not None
        assert (outcome.lost_at, outcome.displacement_at_loss) == (pytest.approx(last[0], abs=1e-9), last[1])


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

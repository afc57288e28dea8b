"""diagrams/pipeline/verification.py and palm_placement.py: the deployable pipeline closes the
hand at k candidates through the station's ports, refines on what the hand reported and
executes the chosen grasp with the same closer."""

import dataclasses

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from diagrams.methods.budgeted import split_for_verification
from diagrams.methods.registry import make_method
from diagrams.pipeline.diagram import MakeGraspPipeline
from diagrams.pipeline.palm_placement import RunVerifiedGrasp, verification_end_time
from diagrams.pipeline.verification import Stage
from diagrams.protocol.outcome import PENDING
from diagrams.protocol.verifier import GraspVerifier
from diagrams.runs.objects import object_rng
from diagrams.runs.propose import grasp_request
from diagrams.station.config import load_station_config
from diagrams.station.palm_mover import SimulatedPalm
from diagrams.systems.point_cloud import make_point_cloud

CANDIDATES, GRASPS, K = 16, 4, 2
# The restoring mode's signatures against GraspVerifier's for the same grasps: the same simulation
# up to floating-point noise in the taxel pressures (measured: theta equal, pressures within 2e-14).
THETA_TOL, PRESSURE_TOL = 1e-12, 1e-9


def _run(hand, can, restore: bool):
    config = load_station_config()
    seed = int(object_rng(0, can.id).integers(2**63 - 1))  # the torch seed palm-diffusion draws first
    pipeline = MakeGraspPipeline(config, hand, can, num_candidates=CANDIDATES, num_grasps=GRASPS, seed=seed,
                                 verify=K)
    simulator = Simulator(pipeline)
    context = simulator.get_mutable_context()
    pipeline.GetInputPort("object.cloud").FixValue(context, make_point_cloud(can.points_O, can.normals_O))
    palm = SimulatedPalm(pipeline.GetSubsystemByName("station"), restore=restore)
    run = RunVerifiedGrasp(simulator, pipeline, palm, verification_end_time(config, K), config.protocol.control_period)
    return pipeline, context, palm, run


@pytest.fixture(scope="module")
def restored(hand, can):
    return _run(hand, can, restore=True)


def test_k_candidates_are_verified_then_one_is_executed_and_judged(restored):
    pipeline, context, palm, run = restored
    status = pipeline.GetOutputPort("verification.status").Eval(context)
    assert run.trials == K + 1 and status[0] == Stage.DONE and status[2] == K
    assert run.outcome.reason != PENDING
    executed = pipeline.GetOutputPort("palm.request").Eval(context)[1:]
    assert np.array_equal(executed, pipeline.GetOutputPort("grasp.refined").Eval(context).q[0])
    assert [d.trial for d in palm.drift] == [1, 2, 3] and palm.drift[0].distance == 0.0


def test_the_chooser_verifies_what_the_budgeted_method_verifies(restored, hand, can):
    pipeline, context, _, _ = restored
    method = make_method("palm-diffusion")
    request = grasp_request(method, can, hand, load_station_config(), CANDIDATES, CANDIDATES, seed=0)
    base = method.propose(dataclasses.replace(request, verifier=None))  # from the cloud, as the methods do
    split = split_for_verification(base.q, can.points_O, can.normals_O, hand, K)
    assert np.array_equal(pipeline.GetOutputPort("grasp.to_verify").Eval(context).q, split.to_verify)


def test_restored_signatures_are_those_of_the_benchmarks_verifier(restored, hand, can):
    pipeline, context, _, _ = restored
    verifier = GraspVerifier(hand, can, load_station_config())
    signatures = pipeline.GetOutputPort("verification.signatures").Eval(context)
    assert len(signatures) == K
    for read in signatures:
        expected = verifier.settle_close(read.q)
        assert np.abs(read.theta - expected.theta).max() < THETA_TOL
        assert np.abs(read.pressure - expected.pressure).max() < PRESSURE_TOL
        assert read.closed_at == pytest.approx(expected.closed_at, abs=1e-12)


def test_without_restoring_the_object_stays_where_the_last_close_left_it(hand, can, restored):
    _, _, _, _ = restored
    _, _, palm, run = _run(hand, can, restore=False)
    assert run.trials == K + 1 and run.outcome.reason != PENDING
    assert palm.drift[0].distance == 0.0 and palm.drift[1].distance > 0.0  # the first close moved it


@pytest.mark.parametrize("kwargs, words", [
    ({"verify": 0}, "verify = 0"),
    ({"verify": CANDIDATES + 1}, f"num_candidates = {CANDIDATES}"),
    ({"hardware": True}, "takes no object model"),
])
def test_bad_pipeline_arguments_are_named(hand, can, kwargs, words):
    with pytest.raises(ValueError, match=words):
        MakeGraspPipeline(load_station_config(), hand, can, num_candidates=CANDIDATES, **kwargs)


def test_a_simulated_pipeline_needs_its_world(hand):
    with pytest.raises(ValueError, match="needs the object's asset"):
        MakeGraspPipeline(load_station_config(), hand, None)

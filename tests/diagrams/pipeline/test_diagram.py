"""diagrams/pipeline/diagram.py: one diagram from a point cloud to an executed grasp."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from diagrams.pipeline.diagram import MakeGraspPipeline, StartGrasp
from diagrams.runs.objects import object_rng
from diagrams.runs.propose import propose_grasps
from diagrams.station.config import load_station_config
from diagrams.systems.point_cloud import make_point_cloud

CANDIDATES, GRASPS = 16, 4


@pytest.fixture(scope="module")
def pipeline(hand, can):
    seed = int(object_rng(0, can.id).integers(2**63 - 1))  # the torch seed palm-diffusion draws first
    return MakeGraspPipeline(load_station_config(), hand, can, num_candidates=CANDIDATES, num_grasps=GRASPS,
                             seed=seed)


@pytest.fixture
def context(pipeline, can):
    context = pipeline.CreateDefaultContext()
    pipeline.GetInputPort("object.cloud").FixValue(context, make_point_cloud(can.points_O, can.normals_O))
    return context


def test_diagram_ranks_as_the_palm_diffusion_method(pipeline, context, hand, can):
    ranked = pipeline.GetOutputPort("grasp.ranked").Eval(context)
    method, _ = propose_grasps("palm-diffusion", can, hand, load_station_config(), CANDIDATES, GRASPS, seed=0)
    assert ranked.q.shape == (GRASPS, 29)
    assert np.array_equal(ranked.q, method.q) and np.array_equal(ranked.scores, method.scores)
    assert np.array_equal(pipeline.GetOutputPort("grasp.q").Eval(context), ranked.q[0])


def test_models_run_once_per_cloud(pipeline, context, can, monkeypatch):
    calls = {"anchor": 0, "sample": 0}
    for name, system, method in (("anchor", "anchor_field", "predict"), ("sample", "sampler", "sample")):
        model = pipeline.GetSubsystemByName(system)._model
        original = getattr(model, method)

        def counted(*args, _original=original, _name=name, **kwargs):
            calls[_name] += 1
            return _original(*args, **kwargs)
        monkeypatch.setattr(model, method, counted)
    StartGrasp(pipeline, context)
    simulator = Simulator(pipeline, context)
    simulator.Initialize()
    simulator.AdvanceTo(0.3)
    for port in ("grasp.q", "grasp.ranked", "object.anchor_scores"):
        pipeline.GetOutputPort(port).Eval(context)
    assert calls == {"anchor": 1, "sample": 1}
    pipeline.GetInputPort("object.cloud").FixValue(context, make_point_cloud(can.points_O[::2], can.normals_O[::2]))
    pipeline.GetOutputPort("grasp.q").Eval(context)
    assert calls == {"anchor": 2, "sample": 2}


def test_pipeline_grasp_has_the_runners_outcome(pipeline, context, can_runner):
    q = StartGrasp(pipeline, context)
    simulator = Simulator(pipeline, context)
    simulator.Initialize()
    simulator.AdvanceTo(3.3)
    outcome = pipeline.GetOutputPort("grasp.outcome").Eval(context)
    expected = can_runner.run(q).outcome
    assert outcome.reason == expected.reason
    assert outcome.displacement == pytest.approx(expected.displacement, abs=1e-12)

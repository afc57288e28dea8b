import numpy as np
import pytest
import torch
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource

from diagrams.pipeline.anchor_field import AnchorField
from diagrams.pipeline.grasp_sampler import GraspSampler
from diagrams.systems.point_cloud import make_point_cloud
from hand_models import HandSpec
from learned.diffusion.grasp_diffusion import GraspDiffusion, GraspDiffusionConfig
from learned.points.free_space import DepthView


@pytest.fixture(scope="module")
def model(hand):
    torch.manual_seed(0)
    return GraspDiffusion(GraspDiffusionConfig.for_hand(hand)).eval()


def build(model, can, num_candidates=6, connect_scores=True):
    builder = DiagramBuilder()
    cloud = builder.AddSystem(ConstantValueSource(AbstractValue.Make(make_point_cloud(can.points_O, can.normals_O))))
    sampler = builder.AddSystem(GraspSampler(model, HandSpec.load(), num_candidates, seed=7))
    builder.Connect(cloud.get_output_port(), sampler.GetInputPort("object.cloud"))
    if connect_scores:
        field = builder.AddSystem(AnchorField())
        builder.Connect(cloud.get_output_port(), field.GetInputPort("object.cloud"))
        builder.Connect(field.GetOutputPort("object.anchor_scores"), sampler.GetInputPort("object.anchor_scores"))
    builder.ExportOutput(sampler.GetOutputPort("grasp.candidates"), "grasp.candidates")
    return builder.Build(), sampler


def test_cloud_and_scores_in_candidate_grasps_out(model, can, hand):
    diagram, sampler = build(model, can)
    candidates = diagram.GetOutputPort("grasp.candidates").Eval(diagram.CreateDefaultContext())
    q = candidates.q
    assert q.shape == (6, 29) and candidates.anchor_index.shape == (6,)
    assert np.all(q[:, 9:] >= hand.lower - 1e-6) and np.all(q[:, 9:] <= hand.upper + 1e-6)
    scores = AnchorField().scores(can.points_O)
    assert np.allclose(q, sampler.candidates(can.points_O, can.normals_O, scores).q)


def test_bad_input_is_a_clear_error(model, can):
    with pytest.raises(ValueError, match="num_candidates must be positive"):
        GraspSampler(model, HandSpec.load(), 0)
    diagram, _ = build(model, can, connect_scores=False)
    with pytest.raises(ValueError, match="anchor_scores must be connected"):
        diagram.GetOutputPort("grasp.candidates").Eval(diagram.CreateDefaultContext())
    _, sampler = build(model, can)
    with pytest.raises(ValueError, match=r"points must have shape \(N, 3\)"):
        sampler.candidates(can.points_O[:, :2], can.normals_O, np.zeros(1024))


def test_the_cameras_views_on_object_views_keep_the_hand_out_of_the_unseen_side(model, can):
    """A view from above fixed on object.views gives the candidates `candidates` gives with it,
    projected otherwise than without it; anything but DepthViews there is named."""
    diagram, sampler = build(model, can)
    viewpoint = np.array([0.0, 0.0, 0.5])
    seen = can.points_O[can.normals_O @ [0.0, 0.0, 1.0] > 0.3]
    views = (DepthView.from_cloud(seen, viewpoint),)
    context = diagram.CreateDefaultContext()
    without = diagram.GetOutputPort("grasp.candidates").Eval(context).q
    sampler.GetInputPort("object.views").FixValue(sampler.GetMyMutableContextFromRoot(context),
                                                  AbstractValue.Make(views))
    with_views = diagram.GetOutputPort("grasp.candidates").Eval(context).q
    scores = AnchorField().scores(can.points_O)
    assert np.allclose(with_views, sampler.candidates(can.points_O, can.normals_O, scores, views).q)
    assert not np.allclose(with_views, without)
    sampler.GetInputPort("object.views").FixValue(sampler.GetMyMutableContextFromRoot(context),
                                                  AbstractValue.Make((np.zeros(3),)))
    with pytest.raises(ValueError, match=r"object.views: expected DepthViews, got \['ndarray'\]"):
        diagram.GetOutputPort("grasp.candidates").Eval(context)

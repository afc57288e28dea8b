import numpy as np
import pytest
import torch
from pydrake.perception import PointCloud

from diagrams.figures.anchors import render_anchor_png
from diagrams.pipeline.anchor_field import AnchorField
from diagrams.systems.point_cloud import make_point_cloud
from learned.points.point_mae import PointMAEConfig
from learned.where2grasp.model import Where2Grasp, Where2GraspConfig, sample_anchors

TINY = Where2GraspConfig(encoder=PointMAEConfig(num_groups=16, group_size=8, width=32, depth=1, heads=2,
                                                token_hidden=(16, 32, 64)), point_width=16, head_hidden=(32,))


@pytest.fixture(scope="module")
def model():
    torch.manual_seed(0)
    return Where2Grasp(TINY).eval()


@pytest.fixture(scope="module")
def points_O():
    return np.random.default_rng(0).uniform(-0.05, 0.05, size=(200, 3))


def test_cloud_in_scores_out(model, points_O):
    field = AnchorField(model)
    assert field.get_input_port(0).get_name() == "object.cloud"
    assert field.get_output_port(0).get_name() == "object.anchor_scores"
    context = field.CreateDefaultContext()
    field.get_input_port(0).FixValue(context, make_point_cloud(points_O, np.ones_like(points_O)))
    s = field.get_output_port(0).Eval(context)
    assert s.shape == (200,) and np.allclose(s, model.predict(points_O))


def test_bad_cloud_names_the_port(model, points_O):
    field = AnchorField(model)
    context = field.CreateDefaultContext()
    field.get_input_port(0).FixValue(context, make_point_cloud(np.zeros((0, 3)), np.zeros((0, 3))))
    with pytest.raises(ValueError, match="object.cloud: the point cloud is empty"):
        field.get_output_port(0).Eval(context)
    field.get_input_port(0).FixValue(context, make_point_cloud(np.full((50, 3), np.nan), np.ones((50, 3))))
    with pytest.raises(ValueError, match="object.cloud: .*non-finite"):
        field.get_output_port(0).Eval(context)
    field.get_input_port(0).FixValue(context, PointCloud(10))
    with pytest.raises(ValueError, match="must have xyzs and normals"):
        field.get_output_port(0).Eval(context)


def test_figure(tmp_path, model, points_O):
    s = model.predict(points_O)
    anchors = sample_anchors(s, 10.0, 5, torch.Generator().manual_seed(0)).numpy()
    path = render_anchor_png(tmp_path / "fig.png", [(points_O, s, anchors)] * 2, ["a", "b"])
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match="panel 0"):
        render_anchor_png(tmp_path / "bad.png", [(points_O, s[:3], anchors)])

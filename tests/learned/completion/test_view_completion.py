"""The view completion: its inputs and its saved form (what the shipped weights say of a view:
`tests/diagrams/methods/test_grasp_projection.py`)."""

import numpy as np
import pytest
import torch

from learned.completion.model import CAMERAS, ViewCompletion, ViewCompletionConfig, camera_directions


def test_one_camera_gives_its_direction_twice_and_two_give_each_their_own():
    one = camera_directions([[0.0, 0.0, 2.0]])
    assert one.shape == (CAMERAS, 3) and np.allclose(one, [[0, 0, 1], [0, 0, 1]])
    two = camera_directions([[3.0, 0.0, 0.0], [0.0, -0.5, 0.0]])
    assert np.allclose(two, [[1, 0, 0], [0, -1, 0]])


@pytest.mark.parametrize("p_KC, words", [(np.zeros((3, 3)) + 1, "1 or 2 camera positions"),
                                          ([[0.0, 0.0, 0.0]], "origin"), ([[np.nan, 0.0, 1.0]], "not finite")])
def test_bad_camera_positions_are_refused_by_name(p_KC, words):
    with pytest.raises(ValueError, match=words):
        camera_directions(p_KC)


def test_the_encoder_must_read_the_normals():
    config = ViewCompletionConfig()
    config.encoder.extra_channels = 0
    with pytest.raises(ValueError, match="extra_channels 3"):
        ViewCompletion(config)


def test_a_saved_completion_loads_to_the_same_distances_within_its_clamp(tmp_path):
    torch.manual_seed(0)
    model = ViewCompletion().eval()
    points = torch.randn(2, 256, 3) * 0.04
    normals = torch.nn.functional.normalize(torch.randn(2, 256, 3), dim=-1)
    cameras = torch.nn.functional.normalize(torch.randn(2, CAMERAS, 3), dim=-1)
    queries = torch.randn(2, 50, 3) * 0.3
    with torch.no_grad():
        phi = model(points, normals, cameras, queries)
        again = ViewCompletion.from_pretrained(model.save_pretrained(tmp_path / "m"))(points, normals, cameras, queries)
    assert phi.shape == (2, 50) and torch.equal(phi, again)
    assert phi.abs().max() <= model.config.clamp

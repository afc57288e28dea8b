import numpy as np
import pytest
import torch

from diagrams.methods.diffusion import DiffusionMethod
from diagrams.methods.interface import GraspRequest
from diagrams.methods.registry import method_names
from learned.grasp_diffusion import GraspDiffusion, GraspDiffusionConfig


@pytest.mark.parametrize("anchored", [True, False])
def test_method_ranks_its_budget_and_returns_g_valid_grasps(hand, can, tmp_path, anchored):
    torch.manual_seed(0)
    GraspDiffusion(GraspDiffusionConfig.for_hand(hand, anchored=anchored)).save_pretrained(tmp_path)

    class Untrained(DiffusionMethod):
        weights = tmp_path

    request = GraspRequest(can.points_O, can.normals_O, can, hand, num_candidates=12, num_grasps=4,
                           rng=np.random.default_rng(0))
    ranked = Untrained().propose(request)
    assert ranked.q.shape == (4, 29) and np.all(np.diff(ranked.scores) <= 0)
    assert np.all(ranked.q[:, 9:] >= hand.lower - 1e-6) and np.all(ranked.q[:, 9:] <= hand.upper + 1e-6)
    again = Untrained().propose(GraspRequest(can.points_O, can.normals_O, can, hand, 12, 4, np.random.default_rng(0)))
    assert np.array_equal(ranked.q, again.q)


def test_both_diffusion_methods_are_registered():
    assert {"palm-diffusion", "diffusion-unanchored"} <= set(method_names())

import numpy as np
import pytest
import torch

from diagrams.methods.diffusion import DiffusionMethod
from diagrams.methods.registry import method_names
from diagrams.runs.propose import grasp_request
from diagrams.station.config import load_station_config
from learned.diffusion.grasp_diffusion import GraspDiffusion, GraspDiffusionConfig


@pytest.mark.parametrize("anchored", [True, False])
def test_method_ranks_its_budget_and_returns_g_valid_grasps(hand, can, tmp_path, anchored):
    torch.manual_seed(0)
    GraspDiffusion(GraspDiffusionConfig.for_hand(hand, anchored=anchored)).save_pretrained(tmp_path)

    class Untrained(DiffusionMethod):
        weights = tmp_path

    method, config = Untrained(), load_station_config()
    ranked = method.propose(grasp_request(method, can, hand, config, candidates=12, grasps=4, seed=0))
    assert ranked.q.shape == (4, 29) and np.all(np.diff(ranked.scores) <= 0)
    assert np.all(ranked.q[:, 9:] >= hand.lower - 1e-6) and np.all(ranked.q[:, 9:] <= hand.upper + 1e-6)
    again = Untrained().propose(grasp_request(method, can, hand, config, 12, 4, seed=0))
    assert np.array_equal(ranked.q, again.q)


def test_both_diffusion_methods_are_registered():
    assert {"palm-diffusion", "diffusion-unanchored"} <= set(method_names())

import numpy as np
import pytest
import torch

from diagrams.methods.diffusion import DiffusionMethod, GraspCandidates, rank_candidates
from diagrams.methods.grasp_projection import CloudPreCheck
from diagrams.methods.interface import GraspRequest
from diagrams.methods.registry import make_method, method_names
from diagrams.runs.propose import grasp_request
from diagrams.station.config import ProtocolConfig, load_station_config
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


def test_the_contact_coverage_reorders_the_passing_grasps_and_never_the_failing_ones():
    """Five grasps: 0 and 1 pass with anchor scores 0.9 and 0.5; 2 and 4 fail the pre-check,
    2 with the best anchor and the most coverage. Without the term 0 leads; with it 1, which
    wraps more, while the failing ones stay last and in their order (2 before 4 by anchor)."""
    candidates = GraspCandidates(np.arange(5.0)[:, None] * np.ones((5, 29)), np.arange(5))
    scores, depth = np.array([0.9, 0.5, 1.0, 0.0, 0.8]), np.array([0.0, 0.0, 0.01, 0.0, 0.01])
    passed, coverage = np.array([True, True, False, True, False]), np.array([2, 20, 0, 0, 40])
    first = [int(q[0]) for q in rank_candidates(candidates, scores, depth, passed, 5).q]
    assert first == [0, 1, 3, 2, 4]
    ranked = rank_candidates(candidates, scores, depth, passed, 5, coverage, contact_weight=0.05)
    assert [int(q[0]) for q in ranked.q] == [1, 0, 3, 2, 4]


def test_from_one_view_palm_diffusion_wraps_more_of_the_can_on_the_completed_cloud(hand, can, can_seen_from_one_side):
    """The can seen from +x: planned on the cloud the learned completion completes (as shipped),
    the best 8 of 32 grasps bring far more of the hand's capsule spheres near the whole can's
    surface (its back included) than planned on the seen cloud, and none goes into it."""
    view = can_seen_from_one_side
    whole = CloudPreCheck.of_cloud(hand, can.points_O, can.normals_O, ProtocolConfig())
    coverage = {}
    for complete in (False, True):
        method = make_method("palm-diffusion")
        method.complete_views = complete
        request = GraspRequest(view.points_O, view.normals_O, hand, 32, 8, np.random.default_rng(0), None,
                               views=view.views)
        depths, coverage[complete] = whole.depths_and_coverage(method.propose(request).q)
    assert make_method("palm-diffusion").complete_views and np.all(depths < whole.protocol.max_penetration)
    assert coverage[True].mean() > 1.4 * coverage[False].mean(), coverage

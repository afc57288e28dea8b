"""diagrams/methods/budgeted.py: the deployable pipeline as a method: k verifications, the cloud's
pre-check only (never the object model's), G grasps, the verified ones first."""

import dataclasses

import numpy as np
import pytest

from diagrams.methods.budgeted import ACCEPT_MARGIN, accept_margin
from diagrams.methods.registry import make_method, method_info
from diagrams.runs.propose import checked_proposal, grasp_request
from diagrams.station.config import load_station_config
from learned.points.free_space import DepthView

CANDIDATES, GRASPS = 16, 4


@pytest.mark.parametrize("name, k", [("tactile-refined-k1", 1), ("tactile-refined-k2", 2)])
def test_k_candidates_are_settle_closed_and_the_model_is_never_pre_checked(hand, can, name, k):
    method = make_method(name)
    request = grasp_request(method, can, hand, load_station_config(), CANDIDATES, GRASPS, seed=0)
    ranked = checked_proposal(method, request)
    counts = request.verifier.counts
    assert counts["settle_close"] == k  # and none of them, nor the ranking, read the model's pre-check:
    assert counts["precheck"] == 0 and counts["settle_close_precheck"] == 0
    assert ranked.q.shape == (GRASPS, 29) and np.all(np.diff(ranked.scores) <= 0)
    verified = np.isfinite(ranked.details["critic_mean"])  # the tactile critic scored it; the proxy the others
    assert verified.sum() <= method.stats.verified <= k and np.all(np.isfinite(ranked.scores))
    assert method_info(name).tactile and not method_info(name).from_cloud


@pytest.mark.parametrize("setting", [{"actor": False}, {"margin": 1.0}])  # no critic gains more than 1
def test_the_actor_off_or_a_margin_past_any_gain_keeps_every_verified_candidate(hand, can, setting):
    method = make_method("tactile-refined-k2")
    for name, value in setting.items():
        setattr(method, name, value)
    request = grasp_request(method, can, hand, load_station_config(), CANDIDATES, GRASPS, seed=0)
    ranked = checked_proposal(method, request)
    refined = ranked.details["refined"]
    assert method.stats.moved == 0 and np.all(refined[np.isfinite(refined)] == 0)


def test_the_actor_keeps_a_step_past_the_margin_from_a_bare_cloud_and_any_gain_from_a_camera():
    view = DepthView(np.ones((4, 4)), (2.0, 2.0, 2.0, 2.0), np.eye(4), 0.05, np.zeros(3))
    assert accept_margin(()) == ACCEPT_MARGIN > 0 and accept_margin((view,)) == 0.0


@pytest.mark.parametrize("k, words", [(0, "k = 0"), (CANDIDATES + 1, f"budget {CANDIDATES}")])
def test_a_budget_outside_the_candidates_is_named(hand, can, k, words):
    method = make_method("tactile-refined-k1")
    method.verify = k
    request = grasp_request(method, can, hand, load_station_config(), CANDIDATES, GRASPS, seed=0)
    with pytest.raises(ValueError, match=words):
        method.propose(request)


def test_a_cloud_alone_cannot_verify(hand, can):
    method = make_method("tactile-refined-k1")
    request = grasp_request(method, can, hand, load_station_config(), CANDIDATES, GRASPS, seed=0)
    with pytest.raises(ValueError, match="palmgrasp pick"):
        method.propose(dataclasses.replace(request, verifier=None))


def test_the_contact_ranking_of_the_base_changes_nothing_the_deployable_path_executes(hand, can, monkeypatch):
    """The coverage term reorders only the candidates that pass the stand-in, which the proxy
    re-sorts anyway: with the term and without it the base ranks differently and the path
    proposes the same grasps."""
    from diagrams.methods.diffusion import PalmDiffusionMethod

    def proposed(name: str, contact_weight: float) -> np.ndarray:
        monkeypatch.setattr(PalmDiffusionMethod, "contact_weight", contact_weight)
        method = make_method(name)
        request = grasp_request(method, can, hand, load_station_config(), CANDIDATES, GRASPS, seed=0)
        return checked_proposal(method, dataclasses.replace(request, verifier=None) if name == "palm-diffusion"
                                else request).q

    weight = PalmDiffusionMethod.contact_weight
    assert weight > 0 and not np.array_equal(proposed("palm-diffusion", weight), proposed("palm-diffusion", 0.0))
    np.testing.assert_array_equal(proposed("tactile-refined-k1", weight), proposed("tactile-refined-k1", 0.0))


def test_the_deployable_contact_term_adds_its_weight_times_the_coverage_to_the_proxy(hand, can):
    """`split_for_verification` with a contact weight scores each passing candidate by the proxy
    plus the weight times its coverage, and verifies the best of those; without it, the proxy alone."""
    from diagrams.methods.budgeted import split_for_verification
    from diagrams.methods.grasp_projection import CloudPreCheck
    from diagrams.station.config import ProtocolConfig

    method = make_method("palm-diffusion")
    request = grasp_request(method, can, hand, load_station_config(), CANDIDATES, CANDIDATES, seed=0)
    candidates = checked_proposal(method, dataclasses.replace(request, verifier=None)).q
    plain, weighted = (split_for_verification(candidates, can.points_O, can.normals_O, hand, 2, contact_weight=w)
                       for w in (0.0, 0.5))
    passing = np.concatenate([plain.to_verify, plain.unverified])
    coverage = CloudPreCheck.of_cloud(hand, can.points_O, can.normals_O, ProtocolConfig()).coverage(passing)
    assert len(passing) > 2 and coverage.max() > coverage.min()  # so the term can reorder them
    by_q = {q.tobytes(): score + 0.5 * c for q, score, c in zip(passing, plain.proxy, coverage)}
    weighted_passing = np.concatenate([weighted.to_verify, weighted.unverified])
    np.testing.assert_allclose(weighted.proxy, [by_q[q.tobytes()] for q in weighted_passing])
    assert np.all(np.diff(weighted.proxy) <= 0) and np.all(np.diff(plain.proxy) <= 0)


def test_the_merged_ranking_adds_the_contact_term_to_each_verified_grasp_as_refined(hand, can):
    """With a contact weight the deployable path's score of a verified grasp is its tactile
    critic's lower bound plus the weight times the coverage at the grasp it executes."""
    from diagrams.methods.grasp_projection import CloudPreCheck
    from diagrams.station.config import ProtocolConfig

    method = make_method("tactile-refined-k2")
    method.contact_weight = 0.5
    request = grasp_request(method, can, hand, load_station_config(), CANDIDATES, GRASPS, seed=0)
    ranked = checked_proposal(method, request)
    verified = np.isfinite(ranked.details["critic_mean"])
    assert verified.any()
    coverage = CloudPreCheck.of_cloud(hand, can.points_O, can.normals_O, ProtocolConfig()).coverage(ranked.q[verified])
    lower_bound = ranked.details["critic_mean"][verified] - ranked.details["critic_std"][verified]
    np.testing.assert_allclose(ranked.scores[verified], lower_bound + 0.5 * coverage, atol=1e-6)
    assert coverage.max() > 0  # so the term is there to see

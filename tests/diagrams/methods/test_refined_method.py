"""TactileRefinedMethod on a real verifier: every candidate verified once, exactly G back, a
refined grasp that fails the pre-check falls back to its candidate."""

import dataclasses

import numpy as np
import pytest
import torch

from diagrams.methods.interface import GraspRequest
from diagrams.methods.refined import TactileRefinedMethod, load_refiner, settle_close
from diagrams.protocol.verifier import GraspVerifier
from diagrams.runs.propose import checked_proposal
from diagrams.station.config import load_station_config
from learned.refiner.model import TactileRefiner, refiner_config_for
from learned.tactile.encoder import GraphTactileEncoder


@pytest.fixture(scope="module", params=["tactile", "no tactile"])
def weights(request, tmp_path_factory):
    """Small refiners: one reading the shipped graph encoder's z_t, one without tactile input."""
    torch.manual_seed(0)
    encoder = GraphTactileEncoder.from_pretrained() if request.param == "tactile" else None
    refiner = TactileRefiner(refiner_config_for(encoder, cloud_dim=256, hidden=16, members=2))
    with torch.no_grad():
        for p in refiner.actor.parameters():
            p.mul_(50)  # an actor that always moves: its steps are accepted wherever the critic rises
    return refiner.save_pretrained(tmp_path_factory.mktemp("refiner"))


def test_every_candidate_is_verified_once_and_g_grasps_come_back(hand, can, weights):
    class Refined(TactileRefinedMethod):
        base = "heuristic"

    Refined.weights = weights
    verifier = GraspVerifier(hand, can, load_station_config())
    request = GraspRequest(can.points_O, can.normals_O, hand, 6, 3, np.random.default_rng(0), verifier)
    method = Refined()
    ranked = checked_proposal(method, request)
    stats, counts = method.stats, verifier.counts
    assert ranked.q.shape == (3, 29) and np.all(np.diff(ranked.scores) <= 0)
    # With tactile input each candidate is settle-closed once (refined grasps are pre-checked, not
    # verified); a refiner that reads no signature settle-closes nothing.
    assert counts["settle_close"] == (6 if load_refiner(weights)[0].config.tactile else 0)
    assert 0 < stats.verified <= 6 and stats.moved + stats.fell_back <= stats.verified
    assert counts["precheck"] >= 6 + stats.moved + stats.fell_back - (6 - stats.verified)
    assert np.all(ranked.scores[: min(3, stats.verified)] > -np.inf)
    # The always-moving actor's steps were accepted somewhere (kept, or pre-checked and fallen back).
    assert stats.moved + stats.fell_back > 0
    assert min(stats.base_s, stats.verify_s, stats.refine_s) > 0  # each stage's wall time is kept
    # Each returned grasp's details: the critic at it, and whether it is a refined grasp.
    verified = ranked.scores > -np.inf
    mean, std = ranked.details["critic_mean"], ranked.details["critic_std"]
    np.testing.assert_allclose(ranked.scores[verified], (mean - std)[verified], rtol=1e-6)
    assert set(ranked.details["refined"][verified]) <= {0.0, 1.0}
    assert ranked.details["refined"][verified].sum() <= stats.moved


def test_a_cloud_alone_cannot_be_refined(hand, can, weights):
    class Refined(TactileRefinedMethod):
        base = "heuristic"

    Refined.weights = weights
    request = GraspRequest(can.points_O, can.normals_O, hand, 4, 2, np.random.default_rng(0), None)
    with pytest.raises(ValueError, match="needs a verifier"):
        Refined().propose(request)


def test_a_signature_that_is_not_finite_is_no_reading(hand, can, power_grasp, monkeypatch):
    verifier = GraspVerifier(hand, can, load_station_config())
    read = settle_close(verifier, power_grasp)
    assert read is not None and np.all(np.isfinite(read.pressure))
    diverged = dataclasses.replace(read, pressure=np.full_like(read.pressure, np.nan))  # what a diverged close reads
    monkeypatch.setattr(verifier, "settle_close", lambda q, precheck=True: diverged)
    assert settle_close(verifier, power_grasp) is None

"""diagrams/force_closure_method.py: the registered 'force-closure' method returns ranked grasps
inside the joint limits that pass the protocol's pre-check on the default object."""

import numpy as np

from diagrams.methods.registry import make_method, method_names
from diagrams.protocol.rollout import RolloutRunner
from diagrams.runs.propose import grasp_request
from diagrams.station.config import load_station_config


def test_force_closure_grasps_are_ranked_valid_and_pass_the_precheck(hand, can):
    assert "force-closure" in method_names()
    method = make_method("force-closure")
    request = grasp_request(method, can, hand, load_station_config(), 16, 8, seed=0)
    assert request.geometry is not None  # the capability it declares
    ranked = method.propose(request)
    assert ranked.q.shape == (8, 29)
    assert np.all(np.diff(ranked.scores) <= 0), "grasps must be ranked best first"
    assert all(hand.check_theta(q[9:], tol=0.0) == [] for q in ranked.q)
    probe = RolloutRunner(hand, can, verification=True, tactile=False)
    failures = [probe.precheck(q)[0] for q in ranked.q]
    assert sum(f is None for f in failures) >= 6, [f.detail for f in failures if f is not None]

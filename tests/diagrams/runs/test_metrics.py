import numpy as np
import pytest

from diagrams.runs.metrics import bootstrap_interval, summarize


def record(object_id, success, reason=None, robust=None, penetration=0.0, cpu_s=0.5):
    return {"object_id": object_id, "success": success, "reason": reason or ("success" if success else "dropped"),
            "robust": robust, "disturbance": {} if robust is not None else None,
            "penetration": penetration, "cpu_s": cpu_s}


def test_sr_is_the_mean_over_objects_of_per_object_rates():
    records = [record("a", True), record("a", False), record("a", False), record("a", False),
               record("b", True), record("b", True)]
    summary = summarize(records, disturbance=False)
    assert summary["sr"] == pytest.approx((0.25 + 1.0) / 2)  # not the pooled 3/6
    low, high = summary["sr_ci95"]
    assert low <= summary["sr"] <= high
    assert summary["reasons"] == {"dropped": 3, "success": 3}
    assert "robust_sr" not in summary


def test_robust_sr_counts_unsimulated_grasps_as_not_robust():
    records = [record("a", True, robust=True), record("a", False, reason="penetration", penetration=0.01),
               record("b", True, robust=False)]
    summary = summarize(records, disturbance=True)
    assert summary["robust_sr"] == pytest.approx((0.5 + 0.0) / 2)
    assert summary["core_seconds_per_rollout"] == pytest.approx(0.5)
    assert summary["penetration_m"]["max"] == pytest.approx(0.01)


def test_bootstrap_interval_narrows_with_more_objects():
    rng = np.random.default_rng(0)
    few = bootstrap_interval(rng.uniform(size=10))
    many = bootstrap_interval(rng.uniform(size=1000))
    assert many[1] - many[0] < few[1] - few[0]


def test_diversity_is_the_per_object_spread_of_palms_and_joints():
    from diagrams.runs.metrics import diversity
    q = lambda x, theta: [x, 0.0, 0.0] + [0.0] * 6 + [theta] * 20
    records = [{"object_id": "a", "q": q(0.0, 0.0)}, {"object_id": "a", "q": q(0.02, 0.2)},
               {"object_id": "b", "q": q(0.5, 1.0)}, {"object_id": "b", "q": q(0.5, 1.0)}]
    found = diversity(records)
    assert abs(found["palm_spread_m"] - 0.005) < 1e-12  # object a: 0.01 m, object b: 0
    assert abs(found["joint_spread_rad"] - 0.05) < 1e-12  # object a: 0.1 rad, object b: 0

import json

import numpy as np
import pytest

from diagrams.runs.metrics import (
    NULL_REASONS,
    bootstrap_interval,
    cost_per_object,
    diversity,
    format_difference,
    format_rates,
    format_share,
    paired_difference,
    success_rates,
    summarize,
)


def record(object_id, success, reason=None, robust=None, penetration=0.0, cpu_s=0.5, **extra):
    return {"object_id": object_id, "success": success, "reason": reason or ("success" if success else "dropped"),
            "robust": robust, "disturbance": {} if robust is not None else None,
            "penetration": penetration, "cpu_s": cpu_s, **extra}


def one_heavy_failure_and_many_single_successes():
    """One procedural object with 30 grasps that all fail, ten random_urdfs objects with one
    grasp each that holds: per object 10/11 held, per grasp 10/40."""
    return ([record("procedural/heavy", False) for _ in range(30)]
            + [record(f"random_urdfs/{i:03d}", True) for i in range(10)])


def test_sr_is_the_mean_over_objects_of_per_object_rates():
    records = [record("procedural/a", True), record("procedural/a", False), record("procedural/a", False),
               record("procedural/a", False), record("ycb/b", True), record("ycb/b", True)]
    summary = summarize(records, disturbance=False)
    assert summary["sr"] == pytest.approx((0.25 + 1.0) / 2)  # not the pooled 3/6
    low, high = summary["sr_ci95"]
    assert low <= summary["sr"] <= high
    assert summary["reasons"] == {"dropped": 3, "success": 3}
    assert "robust_sr" not in summary
    assert summarize(one_heavy_failure_and_many_single_successes(), disturbance=False)["sr"] == pytest.approx(10 / 11)


def test_sr_interval_resamples_objects_not_grasps():
    records = one_heavy_failure_and_many_single_successes()
    low, high = summarize(records, disturbance=False)["sr_ci95"]
    # Over the 11 objects a resample draws the failing object k ~ Binomial(11, 1/11) times:
    # P(k = 0) = 0.35, so the upper bound is 1; P(k >= 3) = 7.2% and P(k >= 4) = 1.4%, so the
    # lower bound is 8/11. Over the 40 grasps the interval would lie around 10/40.
    assert (low, high) == (pytest.approx(8 / 11), pytest.approx(1.0))
    over_grasps = bootstrap_interval(np.array([float(r["success"]) for r in records]))
    assert over_grasps[1] < 0.5 < low


def test_summary_does_not_depend_on_the_order_of_the_records():
    """Workers finish objects in any order; the intervals of the same records must not change with it."""
    rng = np.random.default_rng(3)
    records = [record(f"random_urdfs/{i:03d}", bool(held)) for i in range(40) for held in rng.random(3 + i) < 0.7]
    shuffled = [records[i] for i in rng.permutation(len(records))]
    assert summarize(shuffled, disturbance=False) == summarize(records, disturbance=False)
    assert summarize(records[::-1], disturbance=False)["sr_ci95"] == summarize(records, disturbance=False)["sr_ci95"]


def test_sr_per_source_beside_the_overall_sr():
    records = one_heavy_failure_and_many_single_successes() + [
        record("ycb/011_banana", True, robust=True), record("ycb/011_banana", False, robust=None),
        record("mesh_a", True, robust=False, source="user")]
    summary = summarize(records, disturbance=True)
    assert list(summary["by_source"]) == ["procedural", "random_urdfs", "user", "ycb"]
    procedural, random_urdfs = summary["by_source"]["procedural"], summary["by_source"]["random_urdfs"]
    assert (procedural["objects"], procedural["grasps"], procedural["sr"]) == (1, 30, 0.0)
    assert procedural["sr_ci95"] == (0.0, 0.0)
    assert (random_urdfs["objects"], random_urdfs["grasps"], random_urdfs["sr"]) == (10, 10, 1.0)
    ycb = summary["by_source"]["ycb"]
    assert (ycb["sr"], ycb["robust_sr"]) == (0.5, 0.5)
    assert summary["by_source"]["user"]["robust_sr"] == 0.0
    assert summary["objects"] == 13 and summary["sr"] == pytest.approx(11.5 / 13)
    assert format_rates(random_urdfs) == ("SR 100.0% (95% CI 100.0-100.0), robust SR 0.0% (95% CI 0.0-0.0) "
                                          "on 10 objects, 10 grasps")


def test_a_record_without_a_source_is_an_error_naming_the_object():
    with pytest.raises(ValueError, match="'mesh_a': no 'source'"):
        summarize([record("mesh_a", True)], disturbance=False)
    with pytest.raises(ValueError, match="'ycb/x': records name two sources, 'ycb' and 'user'"):
        summarize([record("ycb/x", True), record("ycb/x", True, source="user")], disturbance=False)


def test_a_summary_is_strict_json_and_says_why_a_value_is_none():
    for records in ([], [record("procedural/a", False, reason="penetration", penetration=None, robust=None)]):
        summary = summarize(records, disturbance=True)
        assert json.loads(json.dumps(summary, allow_nan=False)) == json.loads(json.dumps(summary))
        assert set(summary["null_reasons"]) == {key for key, value in summary.items() if value is None}
        assert summary["core_seconds_per_rollout"] is None and summary["palm_spread_m"] is None
        assert summary["null_reasons"]["core_seconds_per_rollout"] == NULL_REASONS["core_seconds_per_rollout"]
    assert summary["sr"] == 0.0 and summary["by_source"]["procedural"]["grasps"] == 1
    empty = summarize([], disturbance=True)
    assert empty["sr"] is None and empty["robust_sr_ci95"] is None and empty["by_source"] == {}
    assert empty["null_reasons"]["sr"] == "no executed grasps"
    assert format_rates(empty) == "SR n/a (95% CI n/a), robust SR n/a (95% CI n/a) on 0 objects, 0 grasps"


def test_robust_sr_counts_unsimulated_grasps_as_not_robust():
    records = [record("procedural/a", True, robust=True),
               record("procedural/a", False, reason="penetration", penetration=0.01),
               record("procedural/b", True, robust=False)]
    summary = summarize(records, disturbance=True)
    assert summary["robust_sr"] == pytest.approx((0.5 + 0.0) / 2)
    assert summary["core_seconds_per_rollout"] == pytest.approx(0.5)
    assert summary["penetration_m"]["max"] == pytest.approx(0.01)
    assert summary["null_reasons"] == {"palm_spread_m": "no grasp has q", "joint_spread_rad": "no grasp has q"}


def test_paired_difference_per_source_and_without_shared_objects():
    a = [record("procedural/p", True), record("ycb/y", True), record("ycb/z", False), record("ycb/only_a", True)]
    b = [record("procedural/p", False), record("ycb/y", True), record("ycb/z", True)]
    paired = paired_difference(a, b)
    assert (paired["objects"], paired["difference"]) == (3, pytest.approx(0.0))
    assert paired["by_source"]["procedural"]["difference"] == 1.0
    assert (paired["by_source"]["ycb"]["objects"], paired["by_source"]["ycb"]["difference"]) == (2, -0.5)
    none = paired_difference(a, [record("random_urdfs/r", True)])
    assert (none["difference"], none["ci95"], none["by_source"]) == (None, None, {})
    assert none["null_reasons"] == {"difference": "no object in both runs", "ci95": "no object in both runs"}
    json.dumps(none, allow_nan=False)
    assert format_difference(none) == "n/a (no object in both runs)"


def test_bootstrap_interval_narrows_with_more_objects():
    rng = np.random.default_rng(0)
    few = bootstrap_interval(rng.uniform(size=10))
    many = bootstrap_interval(rng.uniform(size=1000))
    assert many[1] - many[0] < few[1] - few[0]
    with pytest.raises(ValueError, match="no values"):
        bootstrap_interval(np.array([]))


def grasp_vector(x, theta):
    """A 29-D grasp vector with palm x and every joint at theta."""
    return [x, 0.0, 0.0] + [0.0] * 6 + [theta] * 20


def test_diversity_is_the_per_object_spread_of_palms_and_joints():
    records = [{"object_id": "a", "q": grasp_vector(0.0, 0.0)}, {"object_id": "a", "q": grasp_vector(0.02, 0.2)},
               {"object_id": "b", "q": grasp_vector(0.5, 1.0)}, {"object_id": "b", "q": grasp_vector(0.5, 1.0)}]
    found = diversity(records)
    assert abs(found["palm_spread_m"] - 0.005) < 1e-12  # object a: 0.01 m, object b: 0
    assert abs(found["joint_spread_rad"] - 0.05) < 1e-12  # object a: 0.1 rad, object b: 0


def test_cost_per_object_splits_proposing_verifying_and_executing():
    def timed(object_id, cpu_s, propose, verify):
        return record(object_id, True, cpu_s=cpu_s, propose_cpu_s=propose, verifier={"cpu_s": verify})

    records = [timed("ycb/a", 1.0, 10.0, 8.0), timed("ycb/a", 2.0, 10.0, 8.0),  # one object, two grasps
               timed("ycb/b", 0.5, 4.0, 0.0), record("ycb/old", True, cpu_s=9.0)]  # a record without timing
    cost = cost_per_object(records)
    assert cost == pytest.approx({"proposing": (2.0 + 4.0) / 2, "verifying": 4.0, "executing": (3.0 + 0.5) / 2})
    assert cost_per_object([record("ycb/old", True)]) == {"proposing": None, "verifying": None, "executing": None}


def test_success_rates_need_only_objects_and_outcomes_and_print_as_a_share():
    records = [{"object_id": f"procedural/{i}", "success": i % 4 != 0} for i in range(8)]
    rates = success_rates(records, seed=0)
    assert (rates["objects"], rates["grasps"], rates["sr"]) == (8, 8, 0.75)
    low, high = rates["sr_ci95"]
    assert low < 0.75 < high
    assert format_share(rates["sr"], rates["sr_ci95"]) == f"75.0% (95% CI {100 * low:.1f}-{100 * high:.1f})"
    assert format_share(None, None) == "n/a (95% CI n/a)"

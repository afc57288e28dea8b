"""The fair-comparison rule holds by construction: what a method gets, exactly G grasps, a
failing method's grasps count as failures, and a modified protocol is labelled so."""

import dataclasses
import json

import numpy as np
import pytest

from diagrams.methods.interface import GraspMethod, GraspRequest, RankedGrasps
from diagrams.methods.registry import make_method, register_method
from diagrams.protocol.rollout import RolloutRunner
from diagrams.protocol.verifier import VerifiedGrasp
from diagrams.runs.evaluation import EvalSettings, run_evaluation
from object_models import ObjectLibrary

G = 2


@register_method("test-peeks-at-outcomes")
class PeeksAtOutcomes(GraspMethod):
    """Ranks by the hold's outcome, as a cheat would, with a runner built from the object."""

    def propose(self, request: GraspRequest) -> RankedGrasps:
        runner = RolloutRunner(request.hand, request.asset)
        ranked = make_method("heuristic").propose(request)
        held = np.array([runner.run(q).outcome.success for q in ranked.q], dtype=float)
        return RankedGrasps(ranked.q, held)


@register_method("test-returns-too-many")
class ReturnsTooMany(GraspMethod):
    def propose(self, request):
        ranked = make_method("heuristic").propose(dataclasses.replace(request, num_grasps=request.num_grasps + 1))
        return ranked


@register_method("test-returns-too-few")
class ReturnsTooFew(GraspMethod):
    def propose(self, request):
        ranked = make_method("heuristic").propose(request)
        return RankedGrasps(ranked.q[:1], ranked.scores[:1])


@register_method("test-fails-on-the-second-object")
class FailsOnTheSecondObject(GraspMethod):
    """The heuristic, except that it raises on the object whose cloud starts at ``hard_point``."""

    hard_point = None

    def propose(self, request):
        if np.array_equal(request.points_O[0], self.hard_point):
            raise RuntimeError("this object is too hard")
        return make_method("heuristic").propose(request)


@register_method("test-verifies-one")
class VerifiesOne(GraspMethod):
    """The heuristic, after settle-closing its best grasp once (phases 1-3, as it may)."""

    def propose(self, request):
        ranked = make_method("heuristic").propose(request)
        VERIFIED.append(request.verifier.settle_close(ranked.q[0]))
        return ranked


VERIFIED: list[VerifiedGrasp] = []


@pytest.fixture(scope="module")
def objects():
    seen = [i for i in ObjectLibrary.default().ids(split="seen") if i.startswith("procedural/")]
    return seen[0], seen[len(seen) // 2]


def run(method, objects, out, **changes):
    settings = EvalSettings(method, "seen", objects=len(objects), grasps=G, candidates=8, disturbance=False,
                            object_ids=tuple(objects), **changes)
    return run_evaluation(settings, out, workers=1, progress=False)


def grasp_records(out):
    return [json.loads(line) for line in (out / "grasps.jsonl").read_text().splitlines()]


@pytest.fixture(scope="module")
def heuristic_run(objects, tmp_path_factory):
    out = tmp_path_factory.mktemp("heuristic")
    return run("heuristic", objects, out), grasp_records(out)


def test_a_method_gets_no_object_model_so_cannot_read_outcomes(objects, tmp_path):
    request_fields = {f.name for f in dataclasses.fields(GraspRequest)}
    assert request_fields == {"points_O", "normals_O", "hand", "num_candidates", "num_grasps", "rng", "verifier",
                              "geometry", "views"}  # views: the cameras' depth images, what a camera reports
    summary = run("test-peeks-at-outcomes", objects, tmp_path)
    found = grasp_records(tmp_path)
    assert summary["sr"] == 0.0 and summary["reasons"] == {"method_error": 2 * G}
    assert all("'GraspRequest' object has no attribute 'asset'" in r["detail"] for r in found)


def test_the_verifier_runs_phases_1_to_3_and_reports_no_outcome(objects, tmp_path):
    VERIFIED.clear()
    summary = run("test-verifies-one", objects[:1], tmp_path)
    settled, = VERIFIED
    assert isinstance(settled, VerifiedGrasp)
    assert {f.name for f in dataclasses.fields(settled)} == {"q", "penetration", "precheck_failure", "theta",
                                                              "pressure", "closed_at"}
    assert settled.precheck_failure is not None or (settled.theta.shape == (20,) and settled.pressure.shape == (424,))
    assert summary["verifier"]["settle_close"] == 1
    assert all(r["verifier"]["settle_close"] == 1 for r in grasp_records(tmp_path))
    # the verification's core-seconds are counted, and within the whole proposal's
    assert all(0 < r["verifier"]["cpu_s"] <= r["propose_cpu_s"] for r in grasp_records(tmp_path))


def test_only_geometry_methods_get_the_sdf(hand, can):
    from diagrams.runs.propose import grasp_request
    from diagrams.station.config import load_station_config
    config = load_station_config()
    assert grasp_request(make_method("heuristic"), can, hand, config, 8, 2, 0).geometry is None
    geometry = grasp_request(make_method("force-closure"), can, hand, config, 8, 2, 0).geometry
    assert {f.name for f in dataclasses.fields(geometry)} == {"sdf"}


@pytest.mark.parametrize("method", ["test-returns-too-many", "test-returns-too-few"])
def test_exactly_g_grasps_are_executed(method, objects, tmp_path):
    summary = run(method, objects[:1], tmp_path)
    found = grasp_records(tmp_path)
    assert len(found) == G and summary["grasps"] == G and summary["sr"] == 0.0
    assert all(r["reason"] == "method_error" and f"grasps for G = {G}" in r["detail"] for r in found)


def test_a_method_that_raises_fails_all_g_grasps_of_the_object(objects, heuristic_run, tmp_path):
    FailsOnTheSecondObject.hard_point = ObjectLibrary.default().load(objects[1]).points_O[0]
    summary = run("test-fails-on-the-second-object", objects, tmp_path)
    _, heuristic_records = heuristic_run
    first = np.mean([r["success"] for r in heuristic_records if r["object_id"] == objects[0]])
    assert summary["objects"] == 2 and summary["grasps"] == 2 * G
    assert summary["sr"] == pytest.approx(first / 2)  # the hard object counts, with SR 0
    assert summary["reasons"]["method_error"] == G and summary["object_errors"] == 0
    failed = [r for r in grasp_records(tmp_path) if r["object_id"] == objects[1]]
    assert [r["grasp_index"] for r in failed] == list(range(G))
    assert all(not r["success"] and "too hard" in r["detail"] for r in failed)


MODIFIED = "protocol:\n  success_displacement: 50\n  hold_duration: 0.2\n"


def test_a_modified_protocol_is_labelled_with_its_differences(objects, tmp_path):
    summary = run("heuristic", objects[:1], tmp_path, station_config=MODIFIED)
    assert summary["protocol_version"] == "v1-modified"
    assert summary["protocol_differences"] == {
        "protocol.hold_duration": {"v1": 2.0, "run": 0.2},
        "protocol.success_displacement": {"v1": 0.02, "run": 50.0}}
    assert {r["protocol_version"] for r in grasp_records(tmp_path)} == {"v1-modified"}
    assert json.loads((tmp_path / "run.json").read_text())["protocol_version"] == "v1-modified"


def test_a_time_step_override_is_a_modified_protocol():
    from diagrams.station.config import resolve_station_yaml
    settings = EvalSettings("heuristic", "seen", 1, 1, 1, station_config=resolve_station_yaml(time_step=0.001))
    assert settings.protocol == ("v1-modified", {"plant.time_step": {"v1": 0.002, "run": 0.001}})


def test_resume_refuses_a_changed_config_and_foreign_records(objects, heuristic_run, tmp_path):
    run("heuristic", objects[:1], tmp_path, station_config=MODIFIED)
    with pytest.raises(ValueError, match="holds a different run .*config_sha256"):
        run("heuristic", objects[:1], tmp_path)
    # A record of another config appended to this run's records is named by file and line.
    _, heuristic_records = heuristic_run
    with open(tmp_path / "grasps.jsonl", "a") as f:
        f.write(json.dumps(heuristic_records[0]) + "\n")
    with pytest.raises(ValueError, match=rf"grasps.jsonl line {G + 1}: a record of another station config"):
        run("heuristic", objects[:1], tmp_path, station_config=MODIFIED)


@pytest.mark.parametrize("workers", [0, -4])
def test_bad_workers_are_refused_before_anything_is_written(objects, tmp_path, workers):
    settings = EvalSettings("heuristic", "seen", 1, 1, 1, object_ids=objects[:1])
    with pytest.raises(ValueError, match=f"--workers {workers}: must be at least 1"):
        run_evaluation(settings, tmp_path / "out", workers=workers, progress=False)
    assert not (tmp_path / "out").exists()

"""diagrams/runs/reexecution.py: stored records are chosen per run and executed again with the
stored outcome kept beside the new one, under v1 or a stress configuration."""

import json

import numpy as np
import pytest

from diagrams.protocol.outcome import DROPPED, SUCCESS
from diagrams.runs.reexecution import by_object, records_on_objects, reexecute_object, sample_records
from diagrams.station.config import resolve_station_yaml
from object_models import DEFAULT_OBJECT_ID


def write_run(folder, records):
    folder.mkdir(parents=True)
    (folder / "grasps.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    return folder


def stored(object_id, index, q, reason=SUCCESS, displacement=0.005):
    return {"object_id": object_id, "source": object_id.split("/")[0], "category": "can", "grasp_index": index,
            "q": [float(v) for v in q], "reason": reason, "displacement": displacement,
            "success": reason == SUCCESS}


def test_a_sample_is_seeded_per_run_and_takes_all_of_a_small_run(tmp_path):
    big = write_run(tmp_path / "big", [stored(f"procedural/o_{i}", 0, np.zeros(29)) for i in range(50)])
    small = write_run(tmp_path / "small", [stored("procedural/o_0", k, np.zeros(29)) for k in range(3)])
    sample = sample_records([big, small], 10, seed=0)
    assert len(sample) == 13 and {r["run"] for r in sample} == {str(big), str(small)}
    assert sample == sample_records([big, small], 10, seed=0) != sample_records([big, small], 10, seed=1)
    assert [r["object_id"] for r in records_on_objects([big, small], ["procedural/o_0"])] == ["procedural/o_0"] * 4
    assert list(by_object(sample)) == list(dict.fromkeys(r["object_id"] for r in sample))


def test_a_run_without_records_is_named(tmp_path):
    empty = write_run(tmp_path / "empty", [])
    with pytest.raises(ValueError, match="run '.*empty': no per-grasp records"):
        sample_records([empty], 10, seed=0)


def test_reexecution_keeps_the_stored_outcome_beside_the_new_one(tmp_path, power_grasp, grasp_at):
    far = grasp_at([0.0, 0.0, 0.25])
    run = write_run(tmp_path / "run", [stored(DEFAULT_OBJECT_ID, 0, power_grasp),
                                       stored(DEFAULT_OBJECT_ID, 1, far, SUCCESS, 0.001)])
    grouped = by_object(sample_records([run], 10, seed=0))
    object_id, results, error = reexecute_object((DEFAULT_OBJECT_ID, grouped, resolve_station_yaml(), 2, 0))
    assert (object_id, error) == (DEFAULT_OBJECT_ID, None)
    held, dropped = results
    assert (held["reason"], held["recorded_reason"], held["stable"]) == (SUCCESS, SUCCESS, True)
    assert len(held["perturbed_reasons"]) == 2 and held["displacement"] < 0.01
    assert (dropped["reason"], dropped["recorded_reason"], dropped["success"]) == (DROPPED, SUCCESS, False)
    assert dropped["recorded_displacement"] == 0.001 and dropped["run"] == str(run)


def test_without_perturbations_stability_is_not_claimed(tmp_path, power_grasp):
    run = write_run(tmp_path / "run", [stored(DEFAULT_OBJECT_ID, 0, power_grasp)])
    grouped = by_object(sample_records([run], 1, seed=0))
    _, (result,), _ = reexecute_object((DEFAULT_OBJECT_ID, grouped, resolve_station_yaml(), 0, 0))
    assert result["stable"] is None and result["perturbed_reasons"] == [] and result["reason"] == SUCCESS


def test_a_bad_object_is_returned_as_an_error(tmp_path):
    run = write_run(tmp_path / "run", [stored("procedural/no_such_object", 0, np.zeros(29))])
    grouped = by_object(sample_records([run], 1, seed=0))
    object_id, results, error = reexecute_object(("procedural/no_such_object", grouped, resolve_station_yaml(), 0, 0))
    assert results == [] and "no_such_object" in error


def test_a_grasp_that_fails_the_precheck_is_recorded_without_a_displacement(tmp_path, grasp_at):
    inside = grasp_at([0.0, 0.0, 0.0])  # the can's centre at the palm's: deep penetration
    run = write_run(tmp_path / "run", [stored(DEFAULT_OBJECT_ID, 0, inside, "penetration", None)])
    grouped = by_object(sample_records([run], 1, seed=0))
    _, (result,), _ = reexecute_object((DEFAULT_OBJECT_ID, grouped, resolve_station_yaml(), 1, 0))
    assert (result["reason"], result["displacement"], result["perturbed_displacements"]) == ("penetration", None,
                                                                                               [None])
    json.dumps(result, allow_nan=False)

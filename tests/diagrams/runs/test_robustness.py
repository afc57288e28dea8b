import dataclasses
import json
import shutil

import pytest

from diagrams.runs.evaluation import EvalSettings, run_evaluation
from diagrams.runs.jsonl import read_jsonl
from diagrams.runs.robustness import ROBUST_FILE, run_robustness
from object_models import ObjectLibrary


@pytest.fixture(scope="module")
def settings():
    seen = [i for i in ObjectLibrary.default().ids(split="seen") if i.startswith("procedural/")]
    return EvalSettings("heuristic", "seen", objects=2, grasps=3, candidates=8, disturbance=False,
                        object_ids=(seen[1], seen[len(seen) // 3]))


@pytest.fixture(scope="module")
def plain_run(settings, tmp_path_factory):
    out = tmp_path_factory.mktemp("plain")
    run_evaluation(settings, out, workers=1, progress=False)
    return out


@pytest.fixture(scope="module")
def disturbed_run(settings, tmp_path_factory):
    out = tmp_path_factory.mktemp("disturbed")
    return run_evaluation(dataclasses.replace(settings, disturbance=True), out, workers=1, progress=False), out


def _by_grasp(records):
    return {(r["object_id"], r["grasp_index"]): r for r in records}


def test_the_test_after_the_fact_equals_the_test_in_the_run(plain_run, disturbed_run, tmp_path):
    run_dir = tmp_path / "run"
    shutil.copytree(plain_run, run_dir)
    summary = run_robustness(run_dir, workers=1, progress=False)
    in_run_summary, in_run_dir = disturbed_run
    expected = _by_grasp(read_jsonl(in_run_dir / "grasps.jsonl"))
    found = _by_grasp(read_jsonl(run_dir / ROBUST_FILE))
    assert found.keys() == expected.keys()
    assert any(r["robust"] for r in expected.values()) and any(r["success"] for r in expected.values())
    for key, record in found.items():
        assert record["robust"] == bool(expected[key]["robust"]), key
        if expected[key]["success"]:
            assert record["disturbance"] == expected[key]["disturbance"], key
    assert summary["robust_sr"] == in_run_summary["robust_sr"] and summary["sr"] == in_run_summary["sr"]
    assert summary["mismatches"] == 0


def test_a_resumed_test_repeats_nothing(plain_run, tmp_path):
    run_dir = tmp_path / "run"
    shutil.copytree(plain_run, run_dir)
    first = run_robustness(run_dir, workers=1, progress=False)
    lines = (run_dir / ROBUST_FILE).read_text()
    assert run_robustness(run_dir, workers=1, progress=False) == first
    assert (run_dir / ROBUST_FILE).read_text() == lines


def test_a_grasp_that_does_not_repeat_its_outcome_is_a_mismatch(plain_run, tmp_path):
    run_dir = tmp_path / "run"
    shutil.copytree(plain_run, run_dir)
    records = read_jsonl(run_dir / "grasps.jsonl")
    held = next(r for r in records if r["success"])
    held["q"][:3] = [0.0, 0.0, 0.0]  # the palm at the object's centroid: the pre-check rejects it
    (run_dir / "grasps.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    summary = run_robustness(run_dir, workers=1, progress=False)
    tampered = _by_grasp(read_jsonl(run_dir / ROBUST_FILE))[held["object_id"], held["grasp_index"]]
    assert summary["mismatches"] == 1 and not tampered["robust"]
    assert "re-executed as 'penetration'" in tampered["mismatch"]


def test_an_unfinished_run_or_one_with_the_test_is_refused(plain_run, disturbed_run, tmp_path):
    with pytest.raises(ValueError, match="already has the disturbance test"):
        run_robustness(disturbed_run[1], progress=False)
    run_dir = tmp_path / "run"
    shutil.copytree(plain_run, run_dir)
    lines = (run_dir / "grasps.jsonl").read_text().splitlines(keepends=True)
    (run_dir / "grasps.jsonl").write_text("".join(lines[:-1]))
    with pytest.raises(ValueError, match="not finished"):
        run_robustness(run_dir, progress=False)


def test_the_test_refuses_a_run_another_process_writes_to(tmp_path):
    import subprocess
    import sys

    (tmp_path / "run.json").write_text("{}")
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time; from pathlib import Path; "
                               "from diagrams.runs.run_lock import directory_lock\n"
                               "with directory_lock(Path(sys.argv[1])):\n print('locked', flush=True); time.sleep(60)",
                               str(tmp_path)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(ValueError, match=f"in use by process {holder.pid}"):
            run_robustness(tmp_path, workers=1, progress=False)
    finally:
        holder.kill()
        holder.wait()

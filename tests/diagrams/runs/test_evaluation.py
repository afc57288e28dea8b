import dataclasses
import json

import numpy as np
import pytest
import torch

from diagrams.protocol.rollout import RolloutRunner
from diagrams.runs.evaluation import EvalSettings, run_evaluation
from object_models import ObjectLibrary

TIMINGS = ("wall_s", "cpu_s", "propose_cpu_s")


def _without_timings(record: dict) -> dict:
    """A record less what depends on the machine's load: its timings and the verifier's core-seconds."""
    kept = {k: v for k, v in record.items() if k not in TIMINGS}
    if kept.get("verifier"):
        kept["verifier"] = {k: v for k, v in kept["verifier"].items() if k != "cpu_s"}
    return kept


@pytest.fixture(scope="module")
def settings():
    seen = [i for i in ObjectLibrary.default().ids(split="seen") if i.startswith("procedural/")]
    return EvalSettings("heuristic", "seen", objects=2, grasps=2, candidates=8, disturbance=False,
                        object_ids=(seen[0], seen[len(seen) // 2]))


def records(out):
    lines = (out / "grasps.jsonl").read_text().splitlines()
    found = [json.loads(line) for line in lines]
    return sorted((_without_timings(r) for r in found),
                  key=lambda r: (r["object_id"], r["grasp_index"]))


@pytest.fixture(scope="module")
def complete_run(settings, tmp_path_factory):
    out = tmp_path_factory.mktemp("complete")
    summary = run_evaluation(settings, out, workers=1, progress=False)
    return out, summary


def strict_json(path):
    """The file's JSON, refusing NaN and Infinity as strict parsers do."""
    def refuse(constant):
        raise ValueError(f"{path}: non-standard JSON constant {constant}")
    return json.loads(path.read_text(), parse_constant=refuse)


def test_run_writes_records_and_summary(complete_run, settings, hand):
    out, summary = complete_run
    found = records(out)
    assert len(found) == 4 and summary["grasps"] == 4 and summary["objects"] == 2
    assert {r["object_id"] for r in found} == set(settings.object_ids)
    assert all(len(r["q"]) == 29 and r["success"] == (r["reason"] == "success") for r in found)
    assert {r["source"] for r in found} == {"procedural"} and {r["split"] for r in found} == {"seen"}
    # The records are the protocol's outcomes: the first grasp re-run directly gives the same one.
    first = found[0]
    again = RolloutRunner(hand, ObjectLibrary.default().load(first["object_id"])).run(np.array(first["q"]))
    assert (again.outcome.reason, again.outcome.success) == (first["reason"], first["success"])
    # SR is the mean over objects of each object's rate, and the summary file is strict JSON.
    rates = [np.mean([r["success"] for r in found if r["object_id"] == oid]) for oid in settings.object_ids]
    on_disk = strict_json(out / "summary.json")
    assert on_disk["sr"] == pytest.approx(np.mean(rates))
    assert sum(on_disk["reasons"].values()) == 4
    assert on_disk["protocol_version"] == "v1" and on_disk["protocol_differences"] == {}
    assert on_disk["method"] == "heuristic" and on_disk["verifier"]["settle_close"] == 0
    manifest = strict_json(out / "run.json")
    assert {r["config_sha256"] for r in found} == {manifest["config_sha256"]} == {on_disk["config_sha256"]}


def test_interrupted_run_resumes_without_repeating_or_losing(complete_run, settings, tmp_path):
    out, _ = complete_run
    lines = (out / "grasps.jsonl").read_text().splitlines(keepends=True)
    (tmp_path / "run.json").write_text((out / "run.json").read_text())
    # Killed after one grasp, in the middle of writing the second.
    (tmp_path / "grasps.jsonl").write_text(lines[0] + lines[1][: len(lines[1]) // 2])
    summary = run_evaluation(settings, tmp_path, workers=1, progress=False)
    assert summary["grasps"] == 4
    assert records(tmp_path) == records(out)


def test_worker_pool_gives_the_same_records(complete_run, settings, tmp_path):
    out, _ = complete_run
    run_evaluation(settings, tmp_path, workers=2, progress=False)
    assert records(tmp_path) == records(out)


def test_other_settings_in_the_same_directory_are_refused(complete_run, settings):
    out, _ = complete_run
    other = EvalSettings("heuristic", "seen", objects=2, grasps=3, candidates=8, disturbance=False,
                         object_ids=settings.object_ids)
    with pytest.raises(ValueError, match="holds a different run .*grasps"):
        run_evaluation(other, out, workers=1, progress=False)


def test_unknown_method_and_split_are_named():
    with pytest.raises(ValueError, match="--method 'nope'"):
        EvalSettings("nope", "seen", 1, 1, 1)
    with pytest.raises(ValueError, match="--split 'train'"):
        EvalSettings("heuristic", "train", 1, 1, 1)


def test_tactile_signatures_are_stored_per_grasp(settings, tmp_path):
    tactile = dataclasses.replace(settings, store_tactile=True, tactile_period=0.02, object_ids=settings.object_ids[:1])
    run_evaluation(tactile, tmp_path, workers=1, progress=False)
    for record in records(tmp_path):
        with np.load(tmp_path / record["tactile_file"]) as arrays:
            assert arrays["pressure"].shape == (424,) and arrays["contact_wrenches"].shape == (16, 6)
            assert arrays["series_pressure"].shape[1] == 424
            assert arrays["series_t"][-1] <= record["closed_at"] + 1e-9


def test_tactile_period_needs_store_tactile():
    with pytest.raises(ValueError, match="--tactile-period 0.01: needs --store-tactile"):
        EvalSettings("heuristic", "seen", 1, 1, 1, tactile_period=0.01)


def test_run_records_the_config_contents_not_a_path(complete_run, tmp_path):
    out, _ = complete_run
    manifest = json.loads((out / "run.json").read_text())
    assert "time_step: 0.002" in manifest["station_config"]
    assert "success_displacement: 0.02" in manifest["station_config"]
    edited = tmp_path / "station.yaml"
    edited.write_text("protocol:\n  hold_duration: 1.0\n")
    from diagrams.station.config import resolve_station_yaml
    settings = EvalSettings("heuristic", "seen", 1, 1, 1, station_config=resolve_station_yaml(edited))
    assert "hold_duration: 1.0" in settings.station_config
    with pytest.raises(ValueError, match="--config: .*hold_durationn"):
        EvalSettings("heuristic", "seen", 1, 1, 1, station_config="protocol:\n  hold_durationn: 1.0\n")


def _weights_copy(tmp_path, name="palm_diffusion"):
    """A copy of shipped weights that a test may damage or replace."""
    import shutil

    from learned.pretrained import SHIPPED_WEIGHTS
    copy = tmp_path / name
    shutil.copytree(SHIPPED_WEIGHTS / name, copy)
    return copy


PALM = dict(objects=1, grasps=1, candidates=2, disturbance=False)


def test_damaged_weights_fail_the_run_before_anything_is_written(tmp_path, monkeypatch):
    from diagrams.methods.diffusion import PalmDiffusionMethod
    weights = _weights_copy(tmp_path)
    data = bytearray((weights / "model.safetensors").read_bytes())
    data[len(data) // 2] ^= 0xFF  # one flipped byte in the middle of the tensors
    (weights / "model.safetensors").write_bytes(bytes(data))
    monkeypatch.setattr(PalmDiffusionMethod, "weights", weights)
    settings = EvalSettings("palm-diffusion", "seen", **PALM)
    with pytest.raises(ValueError, match="--method 'palm-diffusion': its weights cannot be loaded: "
                                         ".*model.safetensors': digest mismatch"):
        run_evaluation(settings, tmp_path / "out", workers=1, progress=False)
    assert not (tmp_path / "out").exists()


def test_run_json_holds_the_weights_digests_and_a_resume_with_other_weights_is_refused_naming_them(
        tmp_path, monkeypatch):
    from diagrams.methods.diffusion import PalmDiffusionMethod
    from learned.diffusion.grasp_diffusion import GraspDiffusion
    from learned.pretrained import SHIPPED_WEIGHTS
    from learned.tensor_files import file_sha256
    weights = _weights_copy(tmp_path)
    monkeypatch.setattr(PalmDiffusionMethod, "weights", weights)
    settings = EvalSettings("palm-diffusion", "seen", **PALM)
    out = tmp_path / "out"
    run_evaluation(settings, out, workers=1, progress=False)
    recorded = json.loads((out / "run.json").read_text())["weights"]
    before = file_sha256(weights / "model.safetensors")
    assert recorded == {str(weights.resolve()): before,
                        "where2grasp": file_sha256(SHIPPED_WEIGHTS / "where2grasp" / "model.safetensors")}
    model = GraspDiffusion.from_pretrained(weights)  # retrained in place: other valid weights in the same folder
    with torch.no_grad():
        next(model.parameters()).add_(1e-3)
    model.save_pretrained(weights, model.provenance)
    after = file_sha256(weights / "model.safetensors")
    lines = (out / "grasps.jsonl").read_text()
    with pytest.raises(ValueError, match=f"differs in: weights: {weights.resolve()} \\({before[:12]} in run.json, "
                                         f"{after[:12]} now\\)"):
        run_evaluation(settings, out, workers=1, progress=False)
    assert (out / "grasps.jsonl").read_text() == lines


def test_an_lcm_hand_driver_is_refused_before_the_run():
    with pytest.raises(ValueError, match="--config: hand_driver is an !LcmHandDriver .*!SimHandDriver"):
        EvalSettings("heuristic", "seen", 1, 1, 1, station_config="hand_driver: !LcmHandDriver {}\n")


def test_a_second_record_of_a_grasp_is_refused_on_resume(complete_run, settings, tmp_path):
    out, _ = complete_run
    lines = (out / "grasps.jsonl").read_text().splitlines(keepends=True)
    (tmp_path / "run.json").write_text((out / "run.json").read_text())
    (tmp_path / "grasps.jsonl").write_text(lines[0] + lines[1] + lines[0])
    with pytest.raises(ValueError, match="grasps.jsonl line 3: a second record of object .* grasp 0 "
                                         "\\(the first is line 1\\)"):
        run_evaluation(settings, tmp_path, workers=1, progress=False)


LOCK_HOLDER = '''
import sys, time
from pathlib import Path
from diagrams.runs.run_lock import directory_lock
with directory_lock(Path(sys.argv[1])):
    print("locked", flush=True)
    time.sleep(300)
'''


@pytest.mark.timeout(120)
def test_a_run_into_a_directory_another_process_writes_to_is_refused_naming_it(complete_run, settings, tmp_path):
    import subprocess
    import sys
    out, _ = complete_run
    for name in ("run.json", "grasps.jsonl"):
        (tmp_path / name).write_text((out / name).read_text().splitlines(keepends=True)[0] if name != "run.json"
                                     else (out / name).read_text())
    before = (tmp_path / "grasps.jsonl").read_text()
    holder = subprocess.Popen([sys.executable, "-c", LOCK_HOLDER, str(tmp_path)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(ValueError, match=f"is in use by process {holder.pid} "):
            run_evaluation(settings, tmp_path, workers=1, progress=False)
        assert (tmp_path / "grasps.jsonl").read_text() == before
    finally:
        holder.kill()
        holder.wait()
    # the dead holder's lock is taken over
    assert run_evaluation(settings, tmp_path, workers=1, progress=False)["grasps"] == 4

import json

import pytest

from diagrams.runs.evaluation import EvalSettings, run_evaluation
from diagrams.runs.manifest import claim_manifest, directory_kind
from object_models import DEFAULT_OBJECT_ID


def listing(directory):
    return sorted((str(p.relative_to(directory)), p.read_bytes() if p.is_file() else None)
                  for p in directory.rglob("*"))


def test_claim_writes_the_manifest_then_accepts_only_the_same_settings(tmp_path):
    out = tmp_path / "new" / "run"
    claim_manifest(out / "build.json", {"seed": 0}, "a different build")
    assert json.loads((out / "build.json").read_text()) == {"seed": 0}
    claim_manifest(out / "build.json", {"seed": 0}, "a different build")
    with pytest.raises(ValueError, match="holds a different build \\(differs in: seed\\)"):
        claim_manifest(out / "build.json", {"seed": 1}, "a different build")
    assert directory_kind(out) == "a dataset build" and directory_kind(tmp_path) is None


@pytest.mark.parametrize("files, manifest, holds", [
    (["run.json"], "build.json", "an eval run \\(run.json\\)"),
    (["grasps.jsonl", "summary.json"], "build.json", "an eval run \\(grasps.jsonl, summary.json\\)"),
    (["build.json"], "run.json", "a dataset build \\(build.json\\)"),
    (["shards/"], "run.json", "a dataset build \\(shards\\)"),
])
def test_a_directory_of_the_other_kind_of_run_is_refused_untouched(tmp_path, files, manifest, holds):
    for name in files:
        (tmp_path / name).mkdir() if name.endswith("/") else (tmp_path / name).write_text("{}")
    before = listing(tmp_path)
    with pytest.raises(ValueError, match=f"'{tmp_path}' holds {holds}, not "):
        claim_manifest(tmp_path / manifest, {"seed": 0}, "another run")
    assert listing(tmp_path) == before


@pytest.mark.parametrize("stray, manifest", [("errors.jsonl", "run.json"), ("grasps.jsonl", "run.json"),
                                             ("errors.jsonl", "build.json")])
def test_a_runs_files_without_its_manifest_are_refused(tmp_path, stray, manifest):
    (tmp_path / stray).write_text('{"object_id": "x", "reason": "y"}\n')
    with pytest.raises(ValueError, match=f"holds {stray} but no {manifest}; refusing"):
        claim_manifest(tmp_path / manifest, {"seed": 0}, "another run")
    assert not (tmp_path / manifest).exists()


def test_an_out_that_is_a_file_or_an_unreadable_manifest_is_a_clear_error(tmp_path):
    (tmp_path / "taken").write_text("notes")
    with pytest.raises(ValueError, match="--out '.*taken': is a file, not a directory"):
        claim_manifest(tmp_path / "taken" / "run.json", {"seed": 0}, "another run")
    (tmp_path / "run.json").write_text('{"seed": ')
    with pytest.raises(ValueError, match="manifest '.*run.json': not valid JSON"):
        claim_manifest(tmp_path / "run.json", {"seed": 0}, "another run")


def test_eval_refuses_a_build_directory_before_writing_anything(tmp_path):
    claim_manifest(tmp_path / "build.json", {"generator": "heuristic"}, "a different build")
    before = listing(tmp_path)
    settings = EvalSettings("heuristic", "seen", 1, 1, 1, object_ids=(DEFAULT_OBJECT_ID,))
    with pytest.raises(ValueError, match="holds a dataset build \\(build.json\\), not an eval run"):
        run_evaluation(settings, tmp_path, workers=1, progress=False)
    assert listing(tmp_path) == before

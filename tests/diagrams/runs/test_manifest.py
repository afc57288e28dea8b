import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from diagrams.runs.evaluation import EvalSettings, run_evaluation
from diagrams.runs.manifest import claim_manifest, directory_kind
from object_models import DEFAULT_OBJECT_ID


def listing(directory):
    return sorted((str(p.relative_to(directory)), p.read_bytes() if p.is_file() else None)
                  for p in directory.rglob("*"))


def test_claim_writes_the_manifest_then_accepts_only_the_same_settings(tmp_path):
    out = tmp_path / "new" / "run"
    with claim_manifest(out / "build.json", {"seed": 0}, "a different build"):
        pass
    assert json.loads((out / "build.json").read_text()) == {"seed": 0}
    with claim_manifest(out / "build.json", {"seed": 0}, "a different build"):
        pass
    with pytest.raises(ValueError, match="holds a different build \\(differs in: seed\\)"):
        with claim_manifest(out / "build.json", {"seed": 1}, "a different build"):
            pass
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
        with claim_manifest(tmp_path / manifest, {"seed": 0}, "another run"):
            pass
    assert listing(tmp_path) == before


@pytest.mark.parametrize("stray, manifest", [("errors.jsonl", "run.json"), ("grasps.jsonl", "run.json"),
                                             ("errors.jsonl", "build.json")])
def test_a_runs_files_without_its_manifest_are_refused(tmp_path, stray, manifest):
    (tmp_path / stray).write_text('{"object_id": "x", "reason": "y"}\n')
    with pytest.raises(ValueError, match=f"holds {stray} but no {manifest}; refusing"):
        with claim_manifest(tmp_path / manifest, {"seed": 0}, "another run"):
            pass
    assert not (tmp_path / manifest).exists()


def test_an_out_that_is_a_file_or_an_unreadable_manifest_is_a_clear_error(tmp_path):
    (tmp_path / "taken").write_text("notes")
    with pytest.raises(ValueError, match="--out '.*taken': is a file, not a directory"):
        with claim_manifest(tmp_path / "taken" / "run.json", {"seed": 0}, "another run"):
            pass
    (tmp_path / "run.json").write_text('{"seed": ')
    with pytest.raises(ValueError, match="manifest '.*run.json': not valid JSON"):
        with claim_manifest(tmp_path / "run.json", {"seed": 0}, "another run"):
            pass


def test_eval_refuses_a_build_directory_before_writing_anything(tmp_path):
    with claim_manifest(tmp_path / "build.json", {"generator": "heuristic"}, "a different build"):
        pass
    before = listing(tmp_path)
    settings = EvalSettings("heuristic", "seen", 1, 1, 1, object_ids=(DEFAULT_OBJECT_ID,))
    with pytest.raises(ValueError, match="holds a dataset build \\(build.json\\), not an eval run"):
        run_evaluation(settings, tmp_path, workers=1, progress=False)
    assert listing(tmp_path) == before


def test_a_differing_manifest_names_every_key_that_differs(tmp_path):
    (tmp_path / "run.json").write_text(json.dumps({"seed": 0, "extra": 1, "weights": {"a": "0" * 64, "b": "1"}}))
    with pytest.raises(ValueError, match=r"differs in: extra \(in run.json, not a setting of this run\); seed; "
                                         r"weights: a \(000000000000 in run.json, ffffffffffff now\), "
                                         r"c \(none in run.json, 2 now\)\)"):
        with claim_manifest(tmp_path / "run.json", {"seed": 1, "weights": {"a": "f" * 64, "b": "1", "c": "2"}},
                            "another run"):
            pass


def test_an_out_below_a_file_is_named_and_nothing_is_written(tmp_path):
    (tmp_path / "notes").write_text("notes")
    with pytest.raises(ValueError, match="--out '.*notes/run': '.*notes' is a file, not a directory"):
        with claim_manifest(tmp_path / "notes" / "run" / "run.json", {"seed": 0}, "another run"):
            pass
    assert (tmp_path / "notes").read_text() == "notes"


READ_ONLY_CLAIM = '''
import sys
from pathlib import Path
from diagrams.runs.manifest import claim_manifest
try:
    with claim_manifest(Path(sys.argv[1]) / "run.json", {"seed": 0}, "another run"):
        pass
except ValueError as error:
    print(error)
'''


# Root may write anywhere: as root, the claim runs without the capabilities that let it.
AS_A_USER = (["setpriv", "--inh-caps=-dac_override,-dac_read_search", "--bounding-set=-dac_override,-dac_read_search"]
             if os.geteuid() == 0 else [])


@pytest.mark.skipif(os.geteuid() == 0 and shutil.which("setpriv") is None, reason="root without setpriv")
def test_a_read_only_out_is_named():
    top = Path(tempfile.mkdtemp())
    try:
        top.chmod(0o755)
        read_only = top / "read_only"
        read_only.mkdir(mode=0o555)
        read_only.chmod(0o555)
        done = subprocess.run([*AS_A_USER, sys.executable, "-c", READ_ONLY_CLAIM, str(read_only / "run")],
                              capture_output=True, text=True, cwd=Path(__file__).parents[3], timeout=120)
        assert f"--out '{read_only}/run': '{read_only}' is not writable by this user" in done.stdout, done.stderr
        assert list(read_only.iterdir()) == []
    finally:
        (top / "read_only").chmod(0o755)
        shutil.rmtree(top)

import base64
import contextlib
import json
import logging
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh
from pydrake.geometry import Meshcat

from diagrams.cli import BROKEN_PIPE_STATUS, TRAINERS, main

ROOT = Path(__file__).parents[2]
MESHCAT_URL = "Meshcat listening for connections"


def test_unknown_method_exits_with_a_named_error(tmp_path, capsys):
    code = main(["eval", "--method", "nope", "--split", "seen", "--objects", "1", "--out", str(tmp_path)])
    assert code == 2
    assert "--method 'nope': unknown" in capsys.readouterr().err


def test_demo_runs_the_default_beside_palm_diffusion_and_prints_the_comparison(tmp_path, capsys, caplog):
    caplog.set_level(logging.INFO, logger="drake")
    assert main(["demo", "--out", str(tmp_path), "--grasps", "2"]) == 0
    assert MESHCAT_URL not in caplog.text, "the demo exits: its Meshcat URL would be dead"
    assert (tmp_path / "anchors.png").stat().st_size > 10_000
    for method in ("tactile-refined", "palm-diffusion"):
        folder = tmp_path / method
        assert (folder / "grasp_0_final.png").stat().st_size > 10_000
        html = (folder / "grasp_0_replay.html").read_text()
        assert "meshcat" in html.lower() and len(html) > 100_000
        assert (folder / "tactile.png").stat().st_size > 10_000
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    assert any(b"tactile/taxels" in base64.b64decode(blob) for blob in blobs), "the replay shows the taxels"
    out = capsys.readouterr().out
    table = out[out.index("procedural/can_00:"):]
    rows = [line.split() for line in table.splitlines()[1:3]]
    assert [row[0] for row in rows] == ["tactile-refined", "palm-diffusion"]
    assert all(re.fullmatch(r"[0-2]/2", row[1]) for row in rows)
    assert out.count("grasp 0:") == 2 and out.count("grasp 1:") == 2


def test_demo_runs_one_method_when_told(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path), "--grasps", "1", "--method", "heuristic"]) == 0
    assert [p.name for p in tmp_path.iterdir() if p.is_dir()] == ["heuristic"]
    assert "heuristic" in capsys.readouterr().out


EVAL = ["eval", "--method", "heuristic", "--split", "seen", "--objects", "1", "--grasps", "1", "--candidates", "2"]


@pytest.mark.parametrize("config, flags, message", [
    ("protocol:\n  hold_duraton: 0.2\n", [], r"The fields \['hold_duraton'\] were unknown"),
    ("protocol:\n  version: v2\n", [], "protocol version 'v2' is not the one this code implements"),
    (None, ["--time-step", "-0.002"], "--time-step -0.002: protocol.control_period 0.004 must be a positive whole"),
    (None, ["--workers", "-4"], "--workers -4: must be at least 1"),
    ("protocol:\n  hold_duration: -2\n", [], "station.yaml: protocol.hold_duration -2.0: must be a finite number > 0"),
    ("protocol:\n  gravity: .nan\n", [], "station.yaml: protocol.gravity nan: must be a finite number > 0"),
    ("contact:\n  friction: -1\n", [], "station.yaml: contact.friction -1.0: must be a finite number >= 0"),
    ("hand_driver: !LcmHandDriver {}\n", [], "--config: hand_driver is an !LcmHandDriver"),
    ("protocol: [\n", [], r"station.yaml: not valid YAML \(line 2, column 1\)"),
    ("protocol:\n  hold_duration: abc\n", [],
     r"station.yaml: key protocol.hold_duration \(line 2\): could not convert string to float: 'abc'"),
    (None, ["--ray-address", "bogus"], r"--ray-address 'bogus': cannot connect \(ValueError: Invalid address"),
], ids=["config-typo", "protocol-version", "time-step", "workers", "hold", "gravity", "friction", "lcm-driver",
        "not-yaml", "wrong-type", "ray-address"])
def test_run_wide_errors_fail_the_eval_before_anything_is_written(tmp_path, capsys, config, flags, message):
    if config is not None:
        (tmp_path / "station.yaml").write_text(config)
        flags = flags + ["--config", str(tmp_path / "station.yaml")]
    out = tmp_path / "out"
    assert main(EVAL + ["--out", str(out)] + flags) == 2
    err = capsys.readouterr().err.strip()
    assert re.search(message, err) and len(err.splitlines()) == 1
    assert not out.exists()


def test_an_out_that_is_a_file_is_named(tmp_path, capsys):
    (tmp_path / "taken").write_text("not a directory")
    assert main(EVAL + ["--out", str(tmp_path / "taken")]) == 2
    assert "taken" in capsys.readouterr().err
    assert (tmp_path / "taken").read_text() == "not a directory"
    assert main(EVAL + ["--out", str(tmp_path / "taken" / "run")]) == 2  # below a file: no NotADirectoryError
    err = capsys.readouterr().err.strip()
    assert err == f"palmgrasp eval: error: --out '{tmp_path}/taken/run': '{tmp_path}/taken' is a file, not a directory"


@pytest.mark.parametrize("source", ["--mesh", "--cloud"])
def test_grasp_checks_its_out_before_the_mesh_is_processed(tmp_path, capsys, monkeypatch, source):
    import diagrams.runs.cloud_grasps as cloud_grasps
    import diagrams.runs.own_object as own_object

    def refuse(*args, **kwargs):
        raise AssertionError("the mesh or cloud was processed")
    monkeypatch.setattr(own_object, "grasp_own_object", refuse)
    monkeypatch.setattr(cloud_grasps, "grasp_cloud_file", refuse)
    (tmp_path / "out").write_text("a file")
    assert main(["grasp", source, str(tmp_path / "mug.stl"), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"palmgrasp grasp: error: --out '{tmp_path}/out': is a file, not a directory"


# As root, a command runs without the capabilities that let root read and write anywhere.
AS_A_USER = (["setpriv", "--inh-caps=-dac_override,-dac_read_search", "--bounding-set=-dac_override,-dac_read_search"]
             if os.geteuid() == 0 else [])


@pytest.mark.skipif(os.geteuid() == 0 and shutil.which("setpriv") is None, reason="root without setpriv")
def test_an_os_error_is_one_line_and_exit_2(tmp_path):
    import tempfile
    top = Path(tempfile.mkdtemp())
    try:
        config = top / "station.yaml"
        config.write_text("protocol:\n  hold_duration: 1.0\n")
        config.chmod(0o000)
        done = subprocess.run([*AS_A_USER, sys.executable, "-m", "diagrams.cli", *EVAL, "--config", str(config),
                               "--out", str(top / "out")], capture_output=True, text=True, cwd=ROOT, timeout=300)
        assert done.returncode == 2, done.stderr
        assert done.stderr.strip() == f"palmgrasp eval: error: [Errno 13] Permission denied: '{config}'"
        assert not (top / "out").exists()
    finally:
        shutil.rmtree(top)


@pytest.mark.realtime
@pytest.mark.timeout(300)
def test_ctrl_c_is_one_line_saying_how_to_resume_and_exit_130(tmp_path):
    """A real Ctrl-C (SIGINT to the process group) while two workers evaluate; the same
    command then resumes the run to its end."""
    import signal
    import time
    command = ["eval", "--method", "heuristic", "--split", "seen", "--objects", "2", "--grasps", "2",
               "--candidates", "4", "--no-disturbance", "--workers", "2", "--out", str(tmp_path / "run")]
    process = subprocess.Popen([sys.executable, "-m", "diagrams.cli", *command], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, cwd=ROOT, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not (tmp_path / "run" / "run.json").exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(3)  # the workers are starting or evaluating
        os.killpg(process.pid, signal.SIGINT)
        _, err = process.communicate(timeout=60)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)
        process.wait()
    assert process.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert err.strip().splitlines()[-1] == ("palmgrasp eval: interrupted; run the same command again to resume "
                                            "(what is finished is kept)")
    assert main(command) == 0
    assert len((tmp_path / "run" / "grasps.jsonl").read_text().splitlines()) == 4


def test_list_objects_names_the_objects_with_category_and_split(capsys):
    assert main(["list", "objects", "--split", "unseen"]) == 0
    rows = [line.split() for line in capsys.readouterr().out.splitlines()]
    assert len(rows) == 200 and {row[-1] for row in rows} == {"unseen"}
    assert main(["list", "objects"]) == 0
    assert "procedural/can_00" in capsys.readouterr().out


# What each built-in method needs: (the object's model, works from a cloud alone, reads tactile).
NEEDS = {"heuristic": (True, False, False), "force-closure": (True, False, False),
         "palm-diffusion": (False, True, False), "diffusion-unanchored": (False, True, False),
         "tactile-refined": (True, False, True), "refined-no-tactile": (True, False, False),
         "refined-mlp-encoder": (True, False, True), "refined-unanchored": (True, False, True),
         "force-closure-refined": (True, False, True)}


def test_list_methods_describes_every_method_with_what_it_needs_and_loads_no_model(capsys, monkeypatch):
    from diagrams.methods.registry import DEFAULT_CLOUD_METHOD, DEFAULT_METHOD, method_info, method_names
    from learned.pretrained import PretrainedModel

    def refuse(*args, **kwargs):
        raise AssertionError("list methods loaded a model")
    monkeypatch.setattr(PretrainedModel, "from_pretrained", classmethod(refuse))
    assert main(["list", "methods"]) == 0
    legend, header, *rows = capsys.readouterr().out.splitlines()
    assert legend.startswith("model: needs the object's model") and header.split()[:4] == [
        "method", "model", "cloud", "tactile"]
    assert [row.split()[0] for row in rows] == method_names()
    assert set(NEEDS) <= set(method_names())
    for row in rows:
        name, *flags = row.split()[:4]
        info = method_info(name)
        assert info.description and info.description in row
        assert flags == ["yes" if need else "-" for need in (info.needs_model, info.from_cloud, info.tactile)]
        if name in NEEDS:
            assert (info.needs_model, info.from_cloud, info.tactile) == NEEDS[name], name
    marked = {row.split()[0]: row for row in rows if "(the default" in row}
    assert list(marked) == sorted({DEFAULT_METHOD, DEFAULT_CLOUD_METHOD})
    assert marked[DEFAULT_METHOD].endswith("(the default)")
    assert marked[DEFAULT_CLOUD_METHOD].endswith("(the default from a cloud)")


@pytest.mark.parametrize("command", [["list", "objects"], ["list", "methods"]], ids=["objects", "methods"])
def test_a_closed_stdout_ends_the_listing_quietly(command):
    """`palmgrasp list objects | head`: the reader is gone before the first write (the listing
    of methods is shorter than stdout's buffer: it fails at the last flush)."""
    read, write = os.pipe()
    os.close(read)
    try:
        done = subprocess.run([sys.executable, "-m", "diagrams.cli", *command], stdout=write,
                              stderr=subprocess.PIPE, text=True, cwd=ROOT, timeout=300)
    finally:
        os.close(write)
    assert done.returncode == BROKEN_PIPE_STATUS
    assert "Traceback" not in done.stderr and "BrokenPipeError" not in done.stderr, done.stderr


def test_a_command_logs_no_meshcat_url_and_a_process_that_stays_does(tmp_path, caplog, monkeypatch):
    import diagrams.runs.own_object as own_object
    caplog.set_level(logging.INFO, logger="drake")
    monkeypatch.setattr(own_object, "grasp_own_object", lambda *args, **kwargs: Meshcat())
    assert main(["grasp", "--mesh", str(tmp_path / "mug.stl")]) == 0
    assert MESHCAT_URL not in caplog.text
    Meshcat()  # after the command: this process serves it, so its URL is worth reading
    assert MESHCAT_URL in caplog.text


def test_grasp_prints_each_grasps_score_to_three_decimals(tmp_path, can, capsys):
    mesh = tmp_path / "mug.stl"
    trimesh.creation.capsule(height=0.08, radius=0.033, count=[16, 16]).export(mesh)
    assert main(["grasp", "--mesh", str(mesh), "--no-sim", "--method", "heuristic", "--grasps", "2",
                 "--candidates", "4", "--out", str(tmp_path / "mesh")]) == 0
    cloud = tmp_path / "can.npz"
    np.savez(cloud, points=can.points_O, normals=can.normals_O)
    assert main(["grasp", "--cloud", str(cloud), "--grasps", "2", "--candidates", "4",
                 "--out", str(tmp_path / "cloud")]) == 0
    scores = [grasp["score"] for run in ("mesh", "cloud")
              for grasp in json.loads((tmp_path / run / "grasps.json").read_text())["grasps"]]
    printed = [line for line in capsys.readouterr().out.splitlines() if line.startswith("grasp ")]
    assert printed == [f"grasp {i % 2}: score {score:.3f}" for i, score in enumerate(scores)]


@pytest.mark.parametrize("model", list(TRAINERS))
def test_train_help_is_the_trainers_own(model, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["train", model, "--help"])
    assert exit_.value.code == 0
    assert "--out OUT" in capsys.readouterr().out  # the trainer's usage, not that of `palmgrasp train`


@pytest.mark.skipif(shutil.which("make") is None, reason="no make")
def test_make_install_says_what_it_installs_and_how_long_before_pip_runs_quietly():
    recipe = subprocess.run(["make", "-n", "-B", "install"], cwd=ROOT, capture_output=True, text=True,
                            check=True).stdout.splitlines()
    install = next(i for i, line in enumerate(recipe) if "pip install" in line and "-e " in line)
    assert re.search(r"^echo .*installing palmgrasp .*about \d+ minutes", recipe[install - 1])


def test_list_methods_keeps_its_columns_for_a_long_name_of_ones_own(capsys, monkeypatch):
    from diagrams.methods import registry
    from diagrams.methods.heuristic import NormalStandoffHeuristic

    long_name = "a-method-of-ones-own-with-a-long-name"
    monkeypatch.setitem(registry._REGISTERED, long_name, NormalStandoffHeuristic)
    assert main(["list", "methods"]) == 0
    row = next(line for line in capsys.readouterr().out.splitlines() if line.startswith(long_name))
    assert row.split()[:4] == [long_name, "yes", "-", "-"]  # the heuristic needs the model, reads no tactile

import base64
import re

import pytest

from diagrams.cli import main


def test_unknown_method_exits_with_a_named_error(tmp_path, capsys):
    code = main(["eval", "--method", "nope", "--split", "seen", "--objects", "1", "--out", str(tmp_path)])
    assert code == 2
    assert "--method 'nope': unknown" in capsys.readouterr().err


def test_demo_writes_replay_and_picture(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path), "--grasps", "2"]) == 0
    assert (tmp_path / "grasp_0_final.png").stat().st_size > 10_000
    html = (tmp_path / "grasp_0_replay.html").read_text()
    assert "meshcat" in html.lower() and len(html) > 100_000
    assert (tmp_path / "tactile.png").stat().st_size > 10_000
    assert (tmp_path / "anchors.png").stat().st_size > 10_000
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    assert any(b"tactile/taxels" in base64.b64decode(blob) for blob in blobs), "the replay shows the taxels"
    out = capsys.readouterr().out
    assert "grasp 0:" in out and "grasp 1:" in out and "/2 grasps held" in out


EVAL = ["eval", "--method", "heuristic", "--split", "seen", "--objects", "1", "--grasps", "1", "--candidates", "2"]


@pytest.mark.parametrize("config, flags, message", [
    ("protocol:\n  hold_duraton: 0.2\n", [], r"The fields \['hold_duraton'\] were unknown"),
    ("protocol:\n  version: v2\n", [], "protocol version 'v2' is not the one this code implements"),
    (None, ["--time-step", "-0.002"], "--time-step -0.002: protocol.control_period 0.004 must be a positive whole"),
    (None, ["--workers", "-4"], "--workers -4: must be at least 1"),
], ids=["config-typo", "protocol-version", "time-step", "workers"])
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


def test_list_names_the_methods_and_the_objects(capsys):
    from diagrams.methods.registry import method_names
    assert main(["list", "methods"]) == 0
    assert capsys.readouterr().out.split() == method_names()
    assert main(["list", "objects", "--split", "unseen"]) == 0
    rows = [line.split() for line in capsys.readouterr().out.splitlines()]
    assert len(rows) == 200 and {row[-1] for row in rows} == {"unseen"}
    assert main(["list", "objects"]) == 0
    assert "procedural/can_00" in capsys.readouterr().out

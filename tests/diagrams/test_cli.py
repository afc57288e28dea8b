import base64
import re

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

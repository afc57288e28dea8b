import dataclasses
import hashlib
import json
from pathlib import Path

import pytest

from mujoco_judge.settings import SETTINGS_FILE, JudgeSettings, load_settings
from object_models.holdout import seen_holdout


def test_the_committed_settings_load_with_the_protocol_friction_and_their_calibration():
    settings = load_settings()
    assert settings.friction == 0.8
    assert settings.calibration["set_sha256"]
    assert settings.physics()["version"] == settings.version


@pytest.mark.parametrize("field, value", [("cone", "round"), ("friction", -0.1), ("time_step", float("nan")),
                                          ("solref", [0.01]), ("solimp", [0.9, 0.95, 0.001, 0.5, 0.5]),
                                          ("iterations", 0), ("condim", 2)])
def test_a_bad_value_is_refused_naming_the_file_and_the_field(tmp_path, field, value):
    values = json.loads(SETTINGS_FILE.read_text())
    values[field] = value
    path = tmp_path / "settings.json"
    path.write_text(json.dumps(values))
    with pytest.raises(ValueError, match=rf"{path}.*JudgeSettings\.{field} "):
        load_settings(path)


def test_an_unknown_or_missing_key_is_refused_naming_it(tmp_path):
    values = json.loads(SETTINGS_FILE.read_text())
    values["friction_typo"] = values.pop("friction")
    path = tmp_path / "settings.json"
    path.write_text(json.dumps(values))
    with pytest.raises(ValueError, match=r"unknown keys \['friction_typo'\], missing keys \['friction'\]"):
        load_settings(path)


def test_settings_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        load_settings().friction = 0.5
    assert isinstance(load_settings(), JudgeSettings)


def test_the_calibration_set_is_the_recorded_file_and_holds_selection_holdout_objects_only():
    calibration = load_settings().calibration
    path = Path(__file__).parents[2] / calibration["set"]
    assert hashlib.sha256(path.read_bytes()).hexdigest() == calibration["set_sha256"]
    objects = {json.loads(line)["object_id"] for line in path.read_text().splitlines()}
    assert len(objects) == calibration["objects"] and objects <= set(seen_holdout("selection"))
    physics = load_settings().physics()
    assert calibration["chosen"] == {name: physics[name] for name in calibration["chosen"]}

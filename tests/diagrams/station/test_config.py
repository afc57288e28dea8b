import re

import pytest

from diagrams.station.config import (
    DEFAULT_STATION_YAML,
    PROTOCOL_VERSION,
    V1_OBJECT_MASS,
    check_station_config,
    load_station_config,
    protocol_label,
    station_config_from_yaml,
    station_config_yaml,
)


def test_default_config_is_protocol_v1():
    config = load_station_config()
    assert config.protocol.version == PROTOCOL_VERSION == "v1"
    assert config.plant.time_step == 0.002 and config.contact.friction == 0.8
    assert config.protocol.hold_duration == 2.0 and config.protocol.success_displacement == 0.02


def test_other_protocol_version_is_refused(tmp_path):
    path = tmp_path / "station.yaml"
    path.write_text("protocol:\n  version: v0\n")
    with pytest.raises(ValueError, match="protocol version 'v0'"):
        load_station_config(path)


def test_missing_file_is_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.yaml"):
        load_station_config(tmp_path / "nope.yaml")


def test_unknown_key_is_refused(tmp_path):
    path = tmp_path / "station.yaml"
    path.write_text("plant:\n  time_stepp: 0.001\n")
    with pytest.raises(ValueError, match="time_stepp"):
        load_station_config(path)


@pytest.mark.parametrize("time_step, ok", [(0.002, True), (0.001, True), (0.003, False), (0.008, False)])
def test_control_period_must_be_whole_plant_steps(time_step, ok):
    config = load_station_config()
    config.plant.time_step = time_step
    if ok:
        check_station_config(config)
    else:
        with pytest.raises(ValueError, match="whole multiple of plant.time_step"):
            check_station_config(config)


def test_unknown_driver_type_is_named(tmp_path):
    path = tmp_path / "station.yaml"
    path.write_text("hand_driver: !SerialHandDriver {}\n")
    with pytest.raises(ValueError, match="station.yaml.*SerialHandDriver"):
        load_station_config(path)


def test_driver_must_name_a_configured_bus():
    with pytest.raises(ValueError, match="hand_driver.lcm_bus 'right' is not one of lcm_buses"):
        station_config_from_yaml("hand_driver: !LcmHandDriver {lcm_bus: right}\n")


def test_the_written_out_config_reads_back_the_same():
    config = load_station_config()
    config.plant.time_step = 0.001
    again = station_config_from_yaml(station_config_yaml(config))
    assert station_config_yaml(again) == station_config_yaml(config) and again.plant.time_step == 0.001
    assert again.plant.contact_model == "point" and isinstance(again.hand_driver, type(config.hand_driver))


@pytest.mark.parametrize("text, message", [
    ("protocol:\n  hold_duration: -2\n", "protocol.hold_duration -2.0: must be a finite number > 0"),
    ("protocol:\n  gravity: .nan\n", "protocol.gravity nan: must be a finite number > 0"),
    ("protocol:\n  settle_duration: .inf\n", "protocol.settle_duration inf: must be a finite number >= 0"),
    ("contact:\n  friction: -1\n", "contact.friction -1.0: must be a finite number >= 0"),
    ("contact:\n  point_contact_stiffness: 0\n", "contact.point_contact_stiffness 0.0: must be a finite number > 0"),
    ("plant:\n  stiction_tolerance: -1\n", "plant.stiction_tolerance -1.0: must be a finite number > 0"),
    ("plant:\n  discrete_contact_approximation: bogus\n", "plant: Unknown discrete_contact_approximation: 'bogus'"),
    ("object_mass:\n  density: 0\n", "object_mass.density 0.0: must be a finite number > 0"),
    ("object_mass:\n  mass_min: 2\n  mass_max: 1\n", "object_mass.mass_min 2.0 exceeds mass_max 1.0"),
], ids=["hold", "gravity", "settle", "friction", "stiffness", "stiction", "approximation", "density", "clamp"])
def test_values_outside_their_range_are_named(text, message):
    with pytest.raises(ValueError, match=f"^station.yaml: {re.escape(message)}$"):
        station_config_from_yaml(text, "station.yaml")


def test_every_shipped_config_is_in_range():
    from pathlib import Path
    for path in Path(DEFAULT_STATION_YAML).parent.glob("*.yaml"):
        load_station_config(path)


def test_a_file_that_is_not_yaml_is_one_error_naming_it_and_the_line(tmp_path):
    path = tmp_path / "station.yaml"
    path.write_text("protocol: [\n")
    with pytest.raises(ValueError, match=r"station.yaml: not valid YAML \(line 2, column 1\): expected the node"):
        load_station_config(path)


@pytest.mark.parametrize("text, key", [
    ("protocol:\n  hold_duration: abc\n", r"protocol.hold_duration \(line 2\): could not convert string to float"),
    ("cameras:\n  - name: a\n    width: abc\n", r"cameras\[0\].width \(line 3\): invalid literal for int"),
    ("hand_driver: !LcmHandDriver {command_period: x}\n", r"hand_driver.command_period \(line 1\)"),
], ids=["float", "int-in-list", "tagged"])
def test_a_value_of_the_wrong_type_names_the_file_and_the_key(tmp_path, text, key):
    path = tmp_path / "station.yaml"
    path.write_text(text)
    with pytest.raises(ValueError, match=f"station.yaml: key {key}"):
        load_station_config(path)


@pytest.mark.parametrize("name, differences", [
    ("low_friction", {"contact.friction": (0.8, 0.5)}),
    ("heavy", {"object_mass.density": (500.0, 1000.0), "object_mass.mass_max": (0.5, 1.0)}),
    ("low_friction_heavy", {"contact.friction": (0.8, 0.5), "object_mass.density": (500.0, 1000.0),
                            "object_mass.mass_max": (0.5, 1.0)}),
])
def test_stress_configurations_are_labelled_never_v1(name, differences):
    label, found = protocol_label(load_station_config(DEFAULT_STATION_YAML.with_name(f"stress_{name}.yaml")))
    assert label == "v1-modified"
    assert {key: (value["v1"], value["run"]) for key, value in found.items()} == differences


def test_protocol_v1_takes_the_asset_mass_and_writes_no_mass_model(can):
    config = load_station_config()
    assert config.object_mass is None and "object_mass" not in station_config_yaml(config)
    assert protocol_label(config) == ("v1", {})
    assert V1_OBJECT_MASS.mass(can.volume) == can.mass

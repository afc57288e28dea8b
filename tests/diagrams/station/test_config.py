import pytest

from diagrams.station.config import (
    PROTOCOL_VERSION,
    check_station_config,
    load_station_config,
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

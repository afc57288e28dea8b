"""Configuration of the grasp station and of the evaluation protocol.

Dataclasses loaded from YAML with ``pydrake.common.yaml.yaml_load_typed``, as Drake's
``hardware_sim`` example does; the same configuration drives simulation and hardware.
``default_station.yaml`` beside this module holds the protocol v1 defaults.
"""

import dataclasses
from pathlib import Path

from pydrake.common.yaml import yaml_load_typed

PROTOCOL_VERSION = "v1"
DEFAULT_STATION_YAML = Path(__file__).with_name("default_station.yaml")

@dataclasses.dataclass
class PlantConfig:
    """The MultibodyPlant: step, discrete solver and hand-object friction."""

    time_step: float = 0.002
    discrete_contact_approximation: str = "lagged"
    friction: float = 0.8

@dataclasses.dataclass
class ProtocolConfig:
    """The settle-close-hold protocol (``shared/design/protocol.md``); lengths in m, angles in rad."""

    version: str = PROTOCOL_VERSION
    max_penetration: float = 0.005
    joint_limit_tolerance: float = 1e-3
    settle_duration: float = 0.1
    close_max_duration: float = 1.0
    closing_speed: float = 3.0
    stall_speed: float = 0.05
    stall_duration: float = 0.1
    squeeze_offset: float = 0.1
    hold_duration: float = 2.0
    success_displacement: float = 0.02
    gravity: float = 9.81
    control_period: float = 0.005

@dataclasses.dataclass
class StationConfig:
    """Everything a station is built from, besides the hand model and the object."""

    plant: PlantConfig = dataclasses.field(default_factory=PlantConfig)
    protocol: ProtocolConfig = dataclasses.field(default_factory=ProtocolConfig)

def load_station_config(filename: Path | str | None = None) -> StationConfig:
    """Reads a StationConfig from YAML (default: the packaged protocol v1 file)."""
    path = Path(filename) if filename is not None else DEFAULT_STATION_YAML
    if not path.is_file():
        raise FileNotFoundError(f"station config '{path}': no such file")
    config = yaml_load_typed(schema=StationConfig, filename=str(path), defaults=StationConfig())
    if config.protocol.version != PROTOCOL_VERSION:
        raise ValueError(
            f"station config '{path}': protocol version '{config.protocol.version}' is not the "
            f"one this code implements ('{PROTOCOL_VERSION}')"
        )
    if config.plant.time_step <= 0 or config.protocol.control_period < config.plant.time_step:
        raise ValueError(
            f"station config '{path}': need 0 < plant.time_step <= protocol.control_period, got "
            f"{config.plant.time_step} and {config.protocol.control_period}"
        )
    return config

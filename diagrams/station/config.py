"""Configuration of the grasp station and of the evaluation protocol.

Dataclasses loaded from YAML with ``pydrake.common.yaml.yaml_load_typed``, as Drake's
``hardware_sim`` example does; the same configuration drives simulation and hardware.
``default_station.yaml`` beside this module holds the protocol v1 defaults.
"""

import dataclasses
from pathlib import Path

from pydrake.common.yaml import yaml_load_typed

from learned.tactile.field import TactileConfig

PROTOCOL_VERSION = "v1"
DEFAULT_STATION_YAML = Path(__file__).with_name("default_station.yaml")

@dataclasses.dataclass
class PlantConfig:
    """The MultibodyPlant: step, discrete solver, and the contact material of every hand and
    object geometry (friction; point-contact stiffness in N/m, combined in series, so a
    hand-object pair has half of it; Hunt-Crossley dissipation in s/m). Explicit stiffness
    and dissipation keep outcomes independent of the time step (protocol v1's 3-point rule),
    which Drake's estimates from the penetration allowance did not, with gravity off."""

    time_step: float = 0.002
    discrete_contact_approximation: str = "lagged"
    friction: float = 0.8
    point_contact_stiffness: float = 2.0e4
    hunt_crossley_dissipation: float = 5.0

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
    control_period: float = 0.004

@dataclasses.dataclass
class StationConfig:
    """Everything a station is built from, besides the hand model and the object."""

    plant: PlantConfig = dataclasses.field(default_factory=PlantConfig)
    protocol: ProtocolConfig = dataclasses.field(default_factory=ProtocolConfig)
    tactile: TactileConfig = dataclasses.field(default_factory=TactileConfig)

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
    check_station_config(config, str(path))
    return config


def check_station_config(config: StationConfig, source: str = "station config") -> None:
    """The control period must be a whole number of plant steps, so that the controller
    samples the plant at step boundaries whatever the step."""
    step, period = config.plant.time_step, config.protocol.control_period
    steps = period / step if step > 0 else 0.0
    if step <= 0 or steps < 1 or abs(steps - round(steps)) > 1e-9:
        raise ValueError(f"{source}: protocol.control_period {period} must be a positive whole "
                         f"multiple of plant.time_step {step}")

"""The scenario of a grasp station: plant, contact material, hand driver, LCM buses, cameras,
the evaluation protocol and the skin model.

Dataclasses loaded from YAML with ``pydrake.common.yaml.yaml_load_typed``, as Drake's
``hardware_sim`` example and ``manipulation``'s ``Scenario`` do; one file drives simulation
(``MakeGraspStation(config, ...)``) and hardware (``hardware=True``: the ``hand_driver`` must
then be an ``!LcmHandDriver``). ``default_station.yaml`` beside this module holds the
protocol v1 defaults. An unknown key, a driver tag that does not exist or a protocol version
other than this code's is an error naming it.
"""

import ast
import dataclasses
import hashlib
import math
import typing
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from pydrake.lcm import DrakeLcmParams
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraConfig

from diagrams.station.cameras import check_camera
from diagrams.systems.skin_field import TactileConfig
from object_models.processing import DENSITY, MASS_MAX, MASS_MIN, clamped_mass

PROTOCOL_VERSION = "v1"
MODIFIED_SUFFIX = "-modified"
# Fields that change neither the physics nor the protocol's decisions.
NOT_PROTOCOL_PARAMETERS = ("tactile.device",)
DEFAULT_STATION_YAML = Path(__file__).with_name("default_station.yaml")


def _protocol_v1_plant() -> MultibodyPlantConfig:
    return MultibodyPlantConfig(time_step=0.002, discrete_contact_approximation="lagged", contact_model="point")


@dataclasses.dataclass
class ContactMaterial:
    """The contact material of every hand and object geometry: Coulomb friction; point-contact
    stiffness in N/m, combined in series, so a hand-object pair has half of it; Hunt-Crossley
    dissipation in s/m. Explicit stiffness and dissipation keep outcomes independent of the
    time step (protocol v1's 3-point rule), which Drake's estimates from the penetration
    allowance did not, with gravity off."""

    friction: float = 0.8
    point_contact_stiffness: float = 2.0e4
    hunt_crossley_dissipation: float = 5.0

    def check(self, source: str = "station config") -> None:
        """ValueError naming ``source`` and the field for a value outside its range (`RANGES`)."""
        _check_ranges(self, "contact", source)


@dataclasses.dataclass
class ObjectMassModel:
    """An object mass other than protocol v1's, for stress configurations (never v1): density
    (kg/m^3) times the mesh volume, clamped to [``mass_min``, ``mass_max``] kg, with the inertia
    of that uniform body. Protocol v1 takes the asset's own mass (`V1_OBJECT_MASS`: 500 kg/m^3,
    clamped to [0.02, 0.5] kg when the object was processed)."""

    density: float = DENSITY
    mass_min: float = MASS_MIN
    mass_max: float = MASS_MAX

    def check(self, source: str = "station config") -> None:
        """ValueError naming ``source`` and the field for a value outside its range."""
        _check_ranges(self, "object_mass", source)
        if self.mass_min > self.mass_max:
            raise ValueError(f"{source}: object_mass.mass_min {self.mass_min} exceeds mass_max {self.mass_max}")

    def mass(self, volume: float) -> float:
        """The mass (kg) of an object of ``volume`` (m^3)."""
        return clamped_mass(volume, self.density, self.mass_min, self.mass_max)


V1_OBJECT_MASS = ObjectMassModel()


@dataclasses.dataclass
class SimHandDriver:
    """The simulated hand: the plant's PD position actuators (gains from the hand model file)
    track ``hand.desired_state``; the tactile sensors read the object's SDF."""


@dataclasses.dataclass
class LcmHandDriver:
    """A hand over LCM (a real one, or ``palmgrasp hand-sim``): ``drake.lcmt_allegro_command``
    (20 joint positions) out on ``command_channel`` every ``command_period`` s;
    ``drake.lcmt_allegro_status`` in on ``status_channel`` and the tactile message
    ``palmgrasp_lcm.lcmt_palmhand_tactile`` on ``tactile_channel``, each published by the hand
    every ``status_period`` s. The watchdog trips when no new status has arrived for
    ``status_timeout`` s: the command then holds the last measured joint positions, or
    ``safe_position`` (20 angles, rad) where one is given."""

    lcm_bus: str = "default"
    command_channel: str = "PALMHAND_COMMAND"
    status_channel: str = "PALMHAND_STATUS"
    tactile_channel: str = "PALMHAND_TACTILE"
    command_period: float = 0.004
    status_period: float = 0.004
    status_timeout: float = 0.1
    safe_position: list[float] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class ProtocolConfig:
    """The settle-close-hold protocol (``docs/protocol.md``); lengths in m, angles in
    rad. ``contact_pressure`` (N/cm^2) and ``contact_tracking_error`` (rad) are how the hand
    closer detects the first contact from what a real hand reports: any taxel pressing harder
    than the first, or any joint lagging its target by more than the second."""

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
    contact_pressure: float = 2.0
    contact_tracking_error: float = 0.3

    def check(self, source: str = "station config") -> None:
        """ValueError naming ``source`` and the field for a value outside its range (`RANGES`),
        so that no run starts whose every grasp is decided by a meaningless value (a negative
        hold, a NaN gravity)."""
        _check_ranges(self, "protocol", source)


# The range of every number of the plant, the contact material and the protocol, as (low,
# whether low itself is allowed); every value must also be finite. Checked before a run claims
# its directory: outside them Drake fails per object, aborts the process, or every outcome is void.
POSITIVE, NON_NEGATIVE = (0.0, False), (0.0, True)
RANGES = {
    "plant": {"time_step": POSITIVE, "penetration_allowance": POSITIVE, "stiction_tolerance": POSITIVE,
              "sap_near_rigid_threshold": NON_NEGATIVE},
    "contact": {"friction": NON_NEGATIVE, "point_contact_stiffness": POSITIVE,
                "hunt_crossley_dissipation": NON_NEGATIVE},
    "object_mass": {"density": POSITIVE, "mass_min": POSITIVE, "mass_max": POSITIVE},
    "protocol": {"max_penetration": NON_NEGATIVE, "joint_limit_tolerance": NON_NEGATIVE,
                 "settle_duration": NON_NEGATIVE, "close_max_duration": POSITIVE, "closing_speed": POSITIVE,
                 "stall_speed": POSITIVE, "stall_duration": NON_NEGATIVE, "squeeze_offset": NON_NEGATIVE,
                 "hold_duration": POSITIVE, "success_displacement": POSITIVE, "gravity": POSITIVE,
                 "control_period": POSITIVE, "contact_pressure": POSITIVE, "contact_tracking_error": POSITIVE},
}


def _check_ranges(section, name: str, source: str) -> None:
    for field, (low, inclusive) in RANGES[name].items():
        value = getattr(section, field)
        inside = isinstance(value, (int, float)) and math.isfinite(value) and (
            value >= low if inclusive else value > low)
        if not inside:
            bound = ">= 0" if inclusive else "> 0"
            raise ValueError(f"{source}: {name}.{field} {value}: must be a finite number {bound}")


@dataclasses.dataclass
class StationConfig:
    """Everything a station is built from, besides the hand model and the object.

    ``plant`` is Drake's own ``MultibodyPlantConfig`` (protocol v1: 2 ms, SAP lagged, point
    contact); ``lcm_buses`` maps bus names to ``DrakeLcmParams`` (``lcm_url``, e.g.
    ``memq://`` or ``udpm://239.255.76.67:7667?ttl=0``); ``cameras`` holds Drake
    ``CameraConfig``s for depth cameras posed in the world frame (`diagrams.station.cameras`;
    none in protocol v1's file, ``camera_station.yaml`` has one); ``object_mass`` is None in
    protocol v1 (the asset's own mass), a `ObjectMassModel` in a stress configuration
    (``stress/``)."""

    plant: MultibodyPlantConfig = dataclasses.field(default_factory=_protocol_v1_plant)
    contact: ContactMaterial = dataclasses.field(default_factory=ContactMaterial)
    object_mass: typing.Optional[ObjectMassModel] = None
    hand_driver: typing.Union[SimHandDriver, LcmHandDriver] = dataclasses.field(default_factory=SimHandDriver)
    lcm_buses: dict[str, DrakeLcmParams] = dataclasses.field(default_factory=lambda: {"default": DrakeLcmParams()})
    cameras: list[CameraConfig] = dataclasses.field(default_factory=list)
    protocol: ProtocolConfig = dataclasses.field(default_factory=ProtocolConfig)
    tactile: TactileConfig = dataclasses.field(default_factory=TactileConfig)


def load_station_config(filename: Path | str | None = None) -> StationConfig:
    """Reads a StationConfig from YAML (default: the packaged protocol v1 file)."""
    path = Path(filename) if filename is not None else DEFAULT_STATION_YAML
    if not path.is_file():
        raise FileNotFoundError(f"station config '{path}': no such file")
    return station_config_from_yaml(path.read_text(), str(path))


def station_config_from_yaml(text: str, source: str = "station config") -> StationConfig:
    """A StationConfig from the YAML text ``text`` (``source`` names it in errors), checked."""
    try:
        config = yaml_load_typed(schema=StationConfig, data=text, defaults=StationConfig())
    except RuntimeError as error:
        raise ValueError(f"{source}: {error}") from None
    except yaml.YAMLError as error:
        where = getattr(error, "problem_mark", None)
        at = f" (line {where.line + 1}, column {where.column + 1})" if where is not None else ""
        problem = getattr(error, "problem", None) or str(error).splitlines()[0]
        raise ValueError(f"{source}: not valid YAML{at}: {problem}") from None
    except (ValueError, TypeError) as error:  # a value of the wrong type: name its key, not only the value
        raise ValueError(f"{source}: {_keys_of_bad_value(text, str(error))}{error}") from None
    if config.protocol.version != PROTOCOL_VERSION:
        raise ValueError(f"{source}: protocol version '{config.protocol.version}' is not the one this code "
                         f"implements ('{PROTOCOL_VERSION}')")
    check_station_config(config, source)
    return config


def _keys_of_bad_value(text: str, message: str) -> str:
    """"key a.b (line n): " for the YAML scalar that ``message`` (a conversion error ending in the
    value's repr, "could not convert string to float: 'abc'") is about; "" when none is found."""
    try:
        value = ast.literal_eval(message.rsplit(": ", 1)[-1])
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except (ValueError, SyntaxError, yaml.YAMLError):
        return ""
    found = []

    def walk(node, path):
        if isinstance(node, yaml.MappingNode):
            for key, child in node.value:
                walk(child, [*path, str(key.value)])
        elif isinstance(node, yaml.SequenceNode):
            for i, child in enumerate(node.value):
                walk(child, [*path, f"[{i}]"])
        elif isinstance(node, yaml.ScalarNode) and node.value == str(value):
            found.append(f"{'.'.join(path).replace('.[', '[')} (line {node.start_mark.line + 1})")

    walk(root, [])
    return f"key {', '.join(found)}: " if found else ""


def station_config_yaml(config: StationConfig) -> str:
    """The whole configuration as YAML text, as runs record it (its contents, not a path)."""
    return yaml_dump_typed(config)


def resolve_station_yaml(filename: Path | str | None = None, time_step: float | None = None) -> str:
    """The YAML text a run records and its workers load: the file ``filename`` (default: the
    packaged protocol v1 file) with ``plant.time_step`` overridden by ``time_step``, checked,
    every field written out."""
    config = load_station_config(filename)
    if time_step is not None:
        config.plant.time_step = time_step
        check_station_config(config, f"--time-step {time_step}")
    return station_config_yaml(config)


def check_station_config(config: StationConfig, source: str = "station config") -> None:
    """The control period must be a whole number of plant steps, so that the protocol's systems
    sample the plant at step boundaries whatever the step; the contact model is point contact."""
    config.protocol.check(source)
    config.contact.check(source)
    if config.object_mass is not None:
        config.object_mass.check(source)
    step, period = config.plant.time_step, config.protocol.control_period
    steps = period / step if step > 0 else 0.0
    if not math.isfinite(steps) or step <= 0 or steps < 1 or abs(steps - round(steps)) > 1e-9:
        raise ValueError(f"{source}: protocol.control_period {period} must be a positive whole "
                         f"multiple of plant.time_step {step}")
    _check_ranges(config.plant, "plant", source)
    if config.plant.contact_model != "point":
        raise ValueError(f"{source}: plant.contact_model '{config.plant.contact_model}': the station's "
                         f"object pieces and hand primitives support only 'point'")
    try:  # Drake's own checks of the plant config (its names: discrete_contact_approximation, ...)
        AddMultibodyPlant(config.plant, DiagramBuilder())
    except RuntimeError as error:
        raise ValueError(f"{source}: plant: {error}") from None
    if isinstance(config.hand_driver, LcmHandDriver) and config.hand_driver.lcm_bus not in config.lcm_buses:
        raise ValueError(f"{source}: hand_driver.lcm_bus '{config.hand_driver.lcm_bus}' is not one of "
                         f"lcm_buses {sorted(config.lcm_buses)}")
    names = [camera.name for camera in config.cameras]
    if len(set(names)) != len(names):
        raise ValueError(f"{source}: cameras: two cameras share a name ({names})")
    for camera in config.cameras:
        check_camera(camera, source)
        if isinstance(config.hand_driver, LcmHandDriver) and camera.lcm_bus != config.hand_driver.lcm_bus:
            raise ValueError(f"{source}: camera '{camera.name}': lcm_bus '{camera.lcm_bus}'; over LCM the "
                             f"cameras' images come on the hand driver's bus '{config.hand_driver.lcm_bus}'")
    config.tactile.check()


def station_config_digest(text: str) -> str:
    """The sha256 of a run's written-out station config (`station_config_yaml`), which its
    manifest and every record carry, so records of two configurations never mix."""
    return hashlib.sha256(text.encode()).hexdigest()


def protocol_parameters(config: StationConfig) -> dict[str, object]:
    """Every parameter that decides a protocol outcome, by dotted name: the plant config, the
    contact material, the object's mass model, the protocol and the skin model (not the
    drivers, buses or cameras)."""
    flat = {f"plant.{field.name}": getattr(config.plant, field.name) for field in MultibodyPlantConfig.__fields__}
    sections = {"contact": config.contact, "object_mass": config.object_mass or V1_OBJECT_MASS,
                "protocol": config.protocol, "tactile": config.tactile}
    for section, values in sections.items():
        for key, value in dataclasses.asdict(values).items():
            flat[f"{section}.{key}"] = value
    return {key: value for key, value in flat.items() if key not in NOT_PROTOCOL_PARAMETERS}


def protocol_label(config: StationConfig) -> tuple[str, dict[str, dict]]:
    """The protocol label of a run and its differences from protocol v1: ``v1`` when every
    protocol parameter has its v1 value, else ``v1-modified`` with each differing parameter
    as ``{name: {"v1": value, "run": value}}``, so a modified run never passes as v1."""
    reference, found = protocol_parameters(StationConfig()), protocol_parameters(config)
    differences = {key: {"v1": reference[key], "run": value} for key, value in found.items()
                   if value != reference[key]}
    return PROTOCOL_VERSION + (MODIFIED_SUFFIX if differences else ""), differences

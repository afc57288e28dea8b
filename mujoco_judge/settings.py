"""The MuJoCo judge's settings: a frozen, versioned dataclass read strictly from a committed file.

``settings_v1.json`` beside this module holds the settings that the judge's figures use: the
simulation (time step, integrator, solver and its iterations) and the contact model (cone,
condim, impratio, solref, solimp, friction), chosen on the calibration set
(`benchmarks/mujoco_calibration.py`), with that set's file and sha256 and the grid's scores in
``calibration`` (information only: nothing reads it to simulate). A missing or unknown key, or a
value outside its range, is a ValueError naming the file and the field.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

SETTINGS_FILE = Path(__file__).with_name("settings_v1.json")
INTEGRATORS = ("euler", "implicit", "implicitfast")
SOLVERS = ("PGS", "CG", "Newton")
CONES = ("pyramidal", "elliptic")
CONDIMS = (1, 3, 4, 6)


@dataclasses.dataclass(frozen=True)
class JudgeSettings:
    """MuJoCo's simulation and contact settings of the judge (``version`` names them in every
    record). ``solref`` is (time constant s, damping ratio), ``solimp`` MuJoCo's five impedance
    numbers; ``friction`` the sliding coefficient of every hand and object geometry (protocol
    v1's physical 0.8), ``torsional_friction`` and ``rolling_friction`` used with condim 4 and 6."""

    version: str
    time_step: float
    integrator: str
    solver: str
    iterations: int
    ls_iterations: int
    noslip_iterations: int
    cone: str
    condim: int
    impratio: float
    solref: tuple[float, float]
    solimp: tuple[float, float, float, float, float]
    friction: float
    torsional_friction: float
    rolling_friction: float
    calibration: dict = dataclasses.field(default_factory=dict, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "solref", tuple(self.solref))
        object.__setattr__(self, "solimp", tuple(self.solimp))
        choices = {"integrator": INTEGRATORS, "solver": SOLVERS, "cone": CONES, "condim": CONDIMS}
        for field, allowed in choices.items():
            if getattr(self, field) not in allowed:
                raise ValueError(f"JudgeSettings.{field} {getattr(self, field)!r}: must be one of {allowed}")
        if not isinstance(self.version, str) or not self.version:
            raise ValueError(f"JudgeSettings.version {self.version!r}: must be a non-empty string")
        for field in ("time_step", "impratio", "friction"):
            _check_number(field, getattr(self, field), positive=True)
        for field in ("torsional_friction", "rolling_friction"):
            _check_number(field, getattr(self, field), positive=False)
        for field in ("iterations", "ls_iterations"):
            if not isinstance(getattr(self, field), int) or getattr(self, field) < 1:
                raise ValueError(f"JudgeSettings.{field} {getattr(self, field)!r}: must be an integer >= 1")
        if not isinstance(self.noslip_iterations, int) or self.noslip_iterations < 0:
            raise ValueError(f"JudgeSettings.noslip_iterations {self.noslip_iterations!r}: must be an integer >= 0")
        if len(self.solref) != 2:
            raise ValueError(f"JudgeSettings.solref {self.solref}: must be (time constant, damping ratio)")
        for value in self.solref:
            _check_number("solref", value, positive=True)
        if len(self.solimp) != 5:
            raise ValueError(f"JudgeSettings.solimp {self.solimp}: must be 5 numbers (dmin, dmax, width, mid, power)")
        dmin, dmax, width, mid, power = self.solimp
        if not (0 < dmin <= dmax < 1 and width > 0 and 0 < mid < 1 and power >= 1):
            raise ValueError(f"JudgeSettings.solimp {self.solimp}: must have 0 < dmin <= dmax < 1, width > 0, "
                             f"0 < mid < 1 and power >= 1")

    def physics(self) -> dict:
        """The fields that change a rollout (all but ``calibration``), as JSON."""
        physics = dataclasses.asdict(self)
        physics.pop("calibration")
        return {k: list(v) if isinstance(v, tuple) else v for k, v in physics.items()}


def _check_number(field: str, value, positive: bool) -> None:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and (
        value > 0 if positive else value >= 0)
    if not ok:
        raise ValueError(f"JudgeSettings.{field} {value!r}: must be a finite number {'> 0' if positive else '>= 0'}")


def settings_from_dict(values: dict, source: str = "mujoco judge settings") -> JudgeSettings:
    """JudgeSettings from a mapping with every field (``calibration`` optional); ``source`` names
    it in errors."""
    fields = {f.name for f in dataclasses.fields(JudgeSettings)}
    if not isinstance(values, dict):
        raise ValueError(f"{source}: expected a JSON object, got {type(values).__name__}")
    unknown, missing = sorted(set(values) - fields), sorted(fields - set(values) - {"calibration"})
    if unknown or missing:
        raise ValueError(f"{source}: unknown keys {unknown}, missing keys {missing}")
    try:
        return JudgeSettings(**values)
    except ValueError as error:
        raise ValueError(f"{source}: {error}") from None


def load_settings(path: Path | str | None = None) -> JudgeSettings:
    """The judge's settings from a JSON file (default: the committed ``settings_v1.json``)."""
    path = Path(path) if path is not None else SETTINGS_FILE
    try:
        values = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise ValueError(f"mujoco judge settings '{path}': {error}") from None
    return settings_from_dict(values, f"mujoco judge settings '{path}'")

"""The hand as data: `HandSpec`, read from the model file (URDF) and its YAML sidecar.

Names, limits, gains and the kinematic tree come from the URDF alone (parsed with
xml.etree); the sidecar adds what the URDF cannot say (palm link, tactile layout, open
pose, closing directions). Frames: H is the palm link frame; every link frame L is the
child frame of the joint that moves it; a joint frame J is fixed in its parent link P at
`X_PJ` and coincides with the child link frame when the joint angle is zero.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np
import yaml

NUM_JOINTS = 20
NUM_TACTILE = 16
DEFAULT_YAML = Path(__file__).with_name("palmhand.yaml")

_DRAKE_NS = "{http://drake.mit.edu}"
_YAML_KEYS = {"model_file", "palm_link", "tactile_links", "open_pose", "closing_direction"}
_YAML_OPTIONAL_KEYS = {"tactile_layout"}


def rpy_to_matrix(rpy) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll), the URDF (and Drake RollPitchYaw) convention."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def make_transform(xyz, rpy) -> np.ndarray:
    """4x4 homogeneous transform from a URDF origin (xyz, rpy)."""
    X = np.eye(4)
    X[:3, :3] = rpy_to_matrix(rpy)
    X[:3, 3] = xyz
    return X


@dataclass(frozen=True, eq=False)
class JointSpec:
    """One revolute joint: parent link P, child link C, joint frame J (= C at angle 0).

    `xyz`, `rpy` is the URDF origin, i.e. X_PJ; `axis_J` is the unit rotation axis in J.
    """

    name: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    axis_J: np.ndarray

    @property
    def X_PJ(self) -> np.ndarray:
        """Pose of the joint frame J in the parent link frame P, as a 4x4 array."""
        return make_transform(self.xyz, self.rpy)


@dataclass(frozen=True, eq=False)
class CollisionPrimitive:
    """A collision shape G on link L: kind 'box' (size = (sx, sy, sz)) or 'capsule'
    (size = (radius, length of the cylindrical part), axis along G's z)."""

    kind: str
    X_LG: np.ndarray
    size: tuple[float, ...]


def _floats(text: str | None, n: int, what: str) -> tuple[float, ...]:
    if text is None:
        raise ValueError(f"{what}: missing")
    try:
        values = tuple(float(v) for v in text.split())
    except ValueError:
        raise ValueError(f"{what}: not numbers: {text!r}") from None
    if len(values) != n:
        raise ValueError(f"{what}: expected {n} numbers, got {len(values)}: {text!r}")
    return values


def _attr(elem: ET.Element, key: str, what: str) -> str:
    value = elem.get(key)
    if value is None:
        raise ValueError(f"{what}: missing attribute {key!r}")
    return value


def _link_of(joint: ET.Element, tag: str, what: str) -> str:
    elem = joint.find(tag)
    if elem is None:
        raise ValueError(f"{what}: missing <{tag}>")
    return _attr(elem, "link", f"{what} <{tag}>")


def _origin(elem: ET.Element, what: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
    origin = elem.find("origin")
    if origin is None:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    return (
        _floats(origin.get("xyz", "0 0 0"), 3, f"{what} origin xyz"),
        _floats(origin.get("rpy", "0 0 0"), 3, f"{what} origin rpy"),
    )


def _readonly(a) -> np.ndarray:
    a = np.array(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class HandSpec:
    """The hand model: names, limits, gains and kinematic tree (from the URDF) plus the
    sidecar's palm link, tactile layout, open pose and closing directions.

    All per-joint arrays have shape (20,) in `joint_names` order (the URDF's joint order);
    `kp`, `kd` are the actuators' <drake:controller_gains>; `joints` the kinematic tree (in
    file order); `link_names` every URDF link in file order, palm first; `tactile_layout`
    the sidecar's optional section of that name, read-only and unchecked (None when absent;
    `hand_models.tactile_layout.TactileLayout.from_hand` interprets it).
    """

    model_path: Path
    name: str
    palm_link: str
    joint_names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    effort_limits: np.ndarray
    velocity_limits: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    open_pose: np.ndarray
    closing_direction: np.ndarray
    is_flexion: np.ndarray
    tactile_links: tuple[str, ...]
    tactile_layout: Mapping | None
    link_names: tuple[str, ...]
    joints: tuple[JointSpec, ...]
    _collisions: Mapping[str, tuple[CollisionPrimitive, ...]] = field(repr=False)

    @classmethod
    def load(cls, yaml_path: Path | None = None) -> HandSpec:
        """Reads the sidecar at `yaml_path` (default: the packaged palmhand.yaml) and the
        model file it names (relative to the sidecar's folder)."""
        yaml_path = Path(yaml_path) if yaml_path is not None else DEFAULT_YAML
        src = f"hand yaml '{yaml_path}'"
        with open(yaml_path) as f:
            cfg = yaml.safe_load(f)
        if not isinstance(cfg, dict):
            raise ValueError(f"{src}: expected a mapping at top level")
        unknown = sorted(set(cfg) - _YAML_KEYS - _YAML_OPTIONAL_KEYS)
        missing = sorted(_YAML_KEYS - set(cfg))
        if unknown:
            raise ValueError(f"{src}: unknown keys {unknown}")
        if missing:
            raise ValueError(f"{src}: missing keys {missing}")

        model_path = (yaml_path.parent / cfg["model_file"]).resolve()
        urdf = _parse_urdf(model_path)
        links = urdf["link_names"]

        palm = cfg["palm_link"]
        if palm not in links:
            raise ValueError(f"{src}: palm_link '{palm}' is not a link of {model_path.name}")
        if palm != urdf["root"]:
            raise ValueError(f"{src}: palm_link '{palm}' is not the root link '{urdf['root']}'")

        tactile = tuple(cfg["tactile_links"])
        bad = [t for t in tactile if t not in links]
        if bad:
            raise ValueError(f"{src}: tactile_links names unknown links {bad}")
        if len(set(tactile)) != len(tactile):
            raise ValueError(f"{src}: tactile_links has duplicates")
        if len(tactile) != NUM_TACTILE:
            raise ValueError(f"{src}: expected {NUM_TACTILE} tactile_links, got {len(tactile)}")

        names = urdf["joint_names"]
        open_pose = _vector_from_mapping(cfg["open_pose"], names, f"{src} open_pose")
        closing = _vector_from_mapping(cfg["closing_direction"], names, f"{src} closing_direction")
        bad = [n for n, c in zip(names, closing) if c not in (-1, 0, 1)]
        if bad:
            raise ValueError(f"{src}: closing_direction must be -1, 0 or +1; bad for {bad}")
        outside = [
            n for n, q, lo, hi in zip(names, open_pose, urdf["lower"], urdf["upper"]) if not lo <= q <= hi
        ]
        if outside:
            raise ValueError(f"{src}: open_pose outside the joint limits for {outside}")
        closing = closing.astype(int)

        return cls(
            model_path=model_path,
            name=urdf["name"],
            palm_link=palm,
            joint_names=names,
            lower=_readonly(urdf["lower"]),
            upper=_readonly(urdf["upper"]),
            effort_limits=_readonly(urdf["effort"]),
            velocity_limits=_readonly(urdf["velocity"]),
            kp=_readonly(urdf["kp"]),
            kd=_readonly(urdf["kd"]),
            open_pose=_readonly(open_pose),
            closing_direction=_readonly(closing),
            is_flexion=_readonly(closing != 0),
            tactile_links=tactile,
            tactile_layout=_frozen(cfg.get("tactile_layout")),
            link_names=links,
            joints=urdf["joints"],
            _collisions=MappingProxyType(urdf["collisions"]),
        )

    @property
    def num_joints(self) -> int:
        return len(self.joint_names)

    def parent_of(self, link: str) -> str | None:
        """The parent link of `link` (None for the palm)."""
        if link not in self.link_names:
            raise ValueError(f"hand '{self.name}': unknown link '{link}'")
        for j in self.joints:
            if j.child == link:
                return j.parent
        return None

    def theta_from_mapping(self, mapping: Mapping[str, float]) -> np.ndarray:
        """Joint angles (20,) in `joint_names` order from {joint_name: angle}; every joint
        must be named exactly once."""
        return _vector_from_mapping(mapping, self.joint_names, f"hand '{self.name}' joint mapping")

    def check_theta(self, theta, tol: float = 1e-3) -> list[str]:
        """Names of the joints whose angle lies outside [lower - tol, upper + tol] (or is NaN)."""
        theta = np.asarray(theta, dtype=float)
        if theta.shape != (self.num_joints,):
            raise ValueError(f"theta: expected shape ({self.num_joints},), got {theta.shape}")
        ok = (theta >= self.lower - tol) & (theta <= self.upper + tol)
        return [n for n, good in zip(self.joint_names, ok) if not good]

    def collision_primitives(self) -> dict[str, list[tuple[str, np.ndarray, tuple[float, ...]]]]:
        """Per link (every name in `link_names`), its collision shapes as
        (kind 'box' | 'capsule', X_LG 4x4, size); see `CollisionPrimitive` for sizes."""
        return {
            link: [(g.kind, g.X_LG.copy(), g.size) for g in self._collisions[link]]
            for link in self.link_names
        }


def _frozen(value):
    """A read-only copy of parsed YAML: mappings become MappingProxyType, lists tuples."""
    if isinstance(value, Mapping):
        return MappingProxyType({k: _frozen(v) for k, v in value.items()})
    if isinstance(value, list):
        return tuple(_frozen(v) for v in value)
    return value


def _vector_from_mapping(mapping, names: tuple[str, ...], what: str) -> np.ndarray:
    if not isinstance(mapping, Mapping):
        raise ValueError(f"{what}: expected a mapping of joint name to value")
    unknown = [k for k in mapping if k not in names]
    if unknown:
        raise ValueError(f"{what}: unknown joints {unknown}")
    missing = [n for n in names if n not in mapping]
    if missing:
        raise ValueError(f"{what}: missing joints {missing}")
    try:
        values = np.array([float(mapping[n]) for n in names])
    except (TypeError, ValueError):
        raise ValueError(f"{what}: values must be numbers") from None
    if not np.all(np.isfinite(values)):
        raise ValueError(f"{what}: values must be finite")
    return values


def _parse_urdf(path: Path) -> dict:
    src = f"hand model '{path}'"
    if not path.is_file():
        raise ValueError(f"{src}: file not found")
    root = ET.parse(path).getroot()
    if root.tag != "robot":
        raise ValueError(f"{src}: root element is <{root.tag}>, expected <robot>")
    name = _attr(root, "name", src)

    link_names, collisions = [], {}
    for link in root.findall("link"):
        lname = _attr(link, "name", f"{src} <link>")
        if lname in collisions:
            raise ValueError(f"{src}: duplicate link '{lname}'")
        link_names.append(lname)
        collisions[lname] = tuple(_parse_collision(c, f"{src} link '{lname}'") for c in link.findall("collision"))

    joints, lower, upper, effort, velocity = [], [], [], [], []
    for joint in root.findall("joint"):
        jname = _attr(joint, "name", f"{src} <joint>")
        what = f"{src} joint '{jname}'"
        if joint.get("type") != "revolute":
            raise ValueError(f"{what}: type '{joint.get('type')}' is not supported (only revolute)")
        parent, child = (_link_of(joint, tag, what) for tag in ("parent", "child"))
        for end in (parent, child):
            if end not in collisions:
                raise ValueError(f"{what}: unknown link '{end}'")
        xyz, rpy = _origin(joint, what)
        axis_elem = joint.find("axis")
        axis = np.array(_floats(axis_elem.get("xyz") if axis_elem is not None else "1 0 0", 3, f"{what} axis"))
        if np.linalg.norm(axis) < 1e-9:
            raise ValueError(f"{what}: axis has zero length")
        limit = joint.find("limit")
        if limit is None:
            raise ValueError(f"{what}: missing <limit>")
        lo, hi, eff, vel = (float(_attr(limit, k, f"{what} <limit>")) for k in ("lower", "upper", "effort", "velocity"))
        if not lo < hi:
            raise ValueError(f"{what}: lower limit {lo} is not below upper limit {hi}")
        joints.append(JointSpec(jname, parent, child, xyz, rpy, _readonly(axis / np.linalg.norm(axis))))
        lower.append(lo)
        upper.append(hi)
        effort.append(eff)
        velocity.append(vel)
    joint_names = tuple(j.name for j in joints)
    if len(set(joint_names)) != len(joint_names):
        raise ValueError(f"{src}: duplicate joint names")
    if len(joints) != NUM_JOINTS:
        raise ValueError(f"{src}: expected {NUM_JOINTS} joints, got {len(joints)}")

    children = [j.child for j in joints]
    if len(set(children)) != len(children):
        raise ValueError(f"{src}: a link is the child of more than one joint")
    roots = [name for name in link_names if name not in children]
    if len(roots) != 1:
        raise ValueError(f"{src}: expected one root link, got {roots}")

    kp, kd = _parse_gains(root, joint_names, src)
    return dict(
        name=name,
        root=roots[0],
        link_names=tuple(link_names),
        joint_names=joint_names,
        joints=tuple(joints),
        lower=np.array(lower),
        upper=np.array(upper),
        effort=np.array(effort),
        velocity=np.array(velocity),
        kp=kp,
        kd=kd,
        collisions=collisions,
    )


def _parse_collision(elem: ET.Element, what: str) -> CollisionPrimitive:
    xyz, rpy = _origin(elem, f"{what} collision")
    geometry = elem.find("geometry")
    shapes = list(geometry) if geometry is not None else []
    if len(shapes) != 1:
        raise ValueError(f"{what}: a <collision> needs exactly one shape in <geometry>")
    shape = shapes[0]
    X_LG = _readonly(make_transform(xyz, rpy))
    if shape.tag == "box":
        return CollisionPrimitive("box", X_LG, _floats(shape.get("size"), 3, f"{what} box size"))
    if shape.tag in ("capsule", f"{_DRAKE_NS}capsule"):
        radius = float(_attr(shape, "radius", f"{what} capsule"))
        length = float(_attr(shape, "length", f"{what} capsule"))
        return CollisionPrimitive("capsule", X_LG, (radius, length))
    raise ValueError(f"{what}: collision shape <{shape.tag}> is not supported (box or capsule)")


def _parse_gains(root: ET.Element, joint_names: tuple[str, ...], src: str) -> tuple[np.ndarray, np.ndarray]:
    """PD gains (kp, kd) per joint from each transmission's <drake:controller_gains>."""
    gains = {}
    for trans in root.findall("transmission"):
        joint, actuator = trans.find("joint"), trans.find("actuator")
        if joint is None or actuator is None:
            raise ValueError(f"{src}: transmission '{trans.get('name')}' needs a <joint> and an <actuator>")
        jname = _attr(joint, "name", f"{src} transmission '{trans.get('name')}' <joint>")
        if jname not in joint_names:
            raise ValueError(f"{src}: transmission '{trans.get('name')}' names unknown joint '{jname}'")
        g = actuator.find(f"{_DRAKE_NS}controller_gains")
        if g is None:
            raise ValueError(f"{src}: actuator of joint '{jname}' has no <drake:controller_gains>")
        what = f"{src} joint '{jname}' controller_gains"
        gains[jname] = (float(_attr(g, "p", what)), float(_attr(g, "d", what)))
    missing = [n for n in joint_names if n not in gains]
    if missing:
        raise ValueError(f"{src}: joints without a transmission: {missing}")
    kp, kd = (np.array([gains[n][i] for n in joint_names]) for i in (0, 1))
    return kp, kd

"""Procedural parametric families: hand-sized shapes built from convex pieces by code.

Object `procedural/<family>_<k:02d>` is instance k of a family. Instance 0 takes the middle of
every parameter range (the family's nominal shape); instance k >= 1 draws each parameter
uniformly from its range with `np.random.default_rng([crc32(family), k])`. Sizes are in metres,
chosen so the largest dimension lies in ~4-20 cm and the smallest is at most ~9 cm. Each family
builds convex pieces; the watertight mesh is their exact union (manifold3d). Pieces overlap
(ring segments by a small angle), so the union fuses them rather than leaving touching faces.
"""

import hashlib
import json
import zlib
from collections.abc import Callable

import numpy as np
import trimesh

from object_models.errors import ObjectError
from object_models.geometry import convex_hull, union
from object_models.processing import RawObject

SOURCE = "procedural"
INSTANCES_PER_FAMILY = 10
SECTIONS = 32  # polygon sides of round cross-sections
OVERLAP = 0.05  # fraction of a ring segment's angle by which neighbouring segments overlap

Pieces = list[trimesh.Trimesh]


def _circle(radius: float, z: float, sections: int = SECTIONS) -> np.ndarray:
    angle = 2.0 * np.pi * np.arange(sections) / sections
    return np.column_stack([radius * np.cos(angle), radius * np.sin(angle), np.full(sections, z)])


def _frustum(r_bottom: float, r_top: float, z0: float, z1: float, sections: int = SECTIONS):
    """A convex frustum (a cylinder when the radii agree) about the z axis from z0 to z1."""
    return convex_hull(np.vstack([_circle(r_bottom, z0, sections), _circle(r_top, z1, sections)]))


def _box(lo, hi) -> trimesh.Trimesh:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return trimesh.creation.box(bounds=np.array([lo, hi]))


def _sector(profile: Callable[[float], np.ndarray], i: int, segments: int, a0=0.0, a1=2 * np.pi):
    """Segment i of `segments`: the convex hull of a cross-section swept over part of [a0, a1].

    `profile(angle)` returns the cross-section's corner points (M,3) at that angle. Each
    segment reaches OVERLAP of a step into the next; the overlap is one-sided, since two
    segments mirror-symmetric about their common plane would cross in degenerate points.
    """
    step = (a1 - a0) / segments
    return convex_hull(np.vstack([profile(a0 + i * step), profile(a0 + (i + 1 + OVERLAP) * step)]))


def _ring_sectors(profile: Callable[[float], np.ndarray], segments: int, a0=0.0, a1=2 * np.pi):
    return [_sector(profile, i, segments, a0, a1) for i in range(segments)]


def _unit_sphere_points(subdivisions: int = 3) -> np.ndarray:
    return trimesh.creation.icosphere(subdivisions=subdivisions).vertices


def box(p) -> Pieces:
    return [_box([0, 0, 0], [p["x"], p["y"], p["z"]])]


def can(p) -> Pieces:
    return [_frustum(p["radius"], p["radius"], 0.0, p["height"], sections=48)]


def sphere(p) -> Pieces:
    return [convex_hull(p["radius"] * _unit_sphere_points())]


def ellipsoid(p) -> Pieces:
    return [convex_hull(_unit_sphere_points() * [p["a"], p["b"], p["c"]])]


def capsule(p) -> Pieces:
    return [trimesh.creation.capsule(height=p["length"], radius=p["radius"], count=[SECTIONS, SECTIONS])]


def frustum(p) -> Pieces:
    return [_frustum(p["r_bottom"], p["r_top"], 0.0, p["height"])]


def torus(p) -> Pieces:
    R, r = p["major_radius"], p["tube_radius"]
    segments = 20
    pieces = []
    for i in range(segments):
        # Odd segments' tubes are 0.1% thicker: equal neighbours' top ridges would cross
        # exactly in one plane, a degenerate case for the union.
        tube = _circle(r * (1.0 + 1e-3 * (i % 2)), 0.0, sections=12)[:, :2]  # (radial offset, z)

        def section(angle, tube=tube):
            radial = R + tube[:, 0]
            return np.column_stack([radial * np.cos(angle), radial * np.sin(angle), tube[:, 1]])

        pieces.append(_sector(section, i, segments))
    return pieces


def bottle(p) -> Pieces:
    body, neck = p["body_radius"], p["neck_radius"]
    z1 = p["body_height"]
    z2 = z1 + p["shoulder_height"]
    z3 = z2 + p["neck_height"]
    return [
        _frustum(body, body, 0.0, z1),
        _frustum(body, neck, z1 - 1e-3, z2),
        _frustum(neck, neck, z2 - 1e-3, z3),
        _frustum(neck + 0.002, neck + 0.002, z3 - 0.012, z3 + 0.003),  # cap
    ]


def _annulus_wall(r_in: float, r_out: float, z0: float, z1: float, segments: int) -> Pieces:
    def section(angle):
        c, s = np.cos(angle), np.sin(angle)
        return np.array([[r * c, r * s, z] for r in (r_in, r_out) for z in (z0, z1)])

    return _ring_sectors(section, segments)


def mug(p) -> Pieces:
    r_out, h = p["radius"], p["height"]
    r_in = r_out - p["wall"]
    base = _frustum(r_out - p["wall"] / 2, r_out - p["wall"] / 2, 0.0, p["wall"], sections=24)
    wall = _annulus_wall(r_in, r_out, 0.0, h, segments=24)
    # Handle: a half ring in the xz plane centred mid-wall at +x, square bar cross-section.
    R, w = p["handle_radius"], p["handle_bar"]
    cx, cz = r_out - p["wall"] / 2, h / 2

    def section(angle):
        radial = np.array([np.cos(angle), 0.0, np.sin(angle)])
        centre = np.array([cx, 0.0, cz]) + R * radial
        return np.array([centre + a * radial + [0.0, b, 0.0] for a in (-w / 2, w / 2) for b in (-w / 2, w / 2)])

    handle = _ring_sectors(section, segments=8, a0=-np.pi / 2, a1=np.pi / 2)
    return [base, *wall, *handle]


def bowl(p) -> Pieces:
    """A spherical-zone shell on a flat foot, in tiers of ring segments."""
    R, t = p["radius"], p["wall"]
    polar = np.linspace(np.radians(25.0), np.radians(p["rim_angle_deg"]), 4)  # from the bottom pole
    # The foot fills the hole below the lowest tier and encloses that tier's edge with 0.5 mm
    # to spare, so no face of the foot meets the shell in a plane.
    r_foot, z_foot = R * np.sin(polar[0]) + 5e-4, R - (R - t) * np.cos(polar[0]) + 5e-4
    pieces = [_frustum(r_foot, r_foot, 0.0, z_foot, sections=24)]
    segments = 16
    overlap = OVERLAP * (polar[1] - polar[0])  # tiers overlap upward like ring segments
    for tier, (lo, hi) in enumerate(zip(polar[:-1], polar[1:] + overlap)):

        def section(angle, lo=lo, hi=hi):
            c, s = np.cos(angle), np.sin(angle)
            return np.array(
                [[r * np.sin(q) * c, r * np.sin(q) * s, R - r * np.cos(q)] for r in (R - t, R) for q in (lo, hi)]
            )

        # Tiers are staggered by half a segment so their side faces are never coplanar.
        a0 = np.pi * tier / segments
        pieces += _ring_sectors(section, segments, a0=a0, a1=a0 + 2 * np.pi)
    return pieces


def l_bracket(p) -> Pieces:
    t, w = p["thickness"], p["width"]
    return [_box([0, 0, 0], [p["leg_x"], w, t]), _box([0, 0, 0], [t, w, p["leg_z"]])]


def hammer(p) -> Pieces:
    L, r = p["handle_length"], p["handle_radius"]
    head, s = p["head_length"], p["head_section"]
    return [
        _frustum(r, r, 0.0, L + s / 2),
        _box([-head / 2, -s / 2, L - s / 2], [head / 2, s / 2, L + s / 2]),
    ]


def prism(p) -> Pieces:
    return [_frustum(p["circumradius"], p["circumradius"], 0.0, p["height"], sections=int(p["sides"]))]


def superquadric(p) -> Pieces:
    """(|x/a|^(2/e2) + |y/b|^(2/e2))^(e2/e1) + |z/c|^(2/e1) <= 1; convex since e1, e2 <= 1."""
    eta, omega = np.meshgrid(np.linspace(-np.pi / 2, np.pi / 2, 25), np.linspace(-np.pi, np.pi, 48, endpoint=False))

    def spow(x, e):
        return np.sign(x) * np.abs(x) ** e

    e1, e2 = p["e1"], p["e2"]
    x = p["a"] * spow(np.cos(eta), e1) * spow(np.cos(omega), e2)
    y = p["b"] * spow(np.cos(eta), e1) * spow(np.sin(omega), e2)
    z = p["c"] * spow(np.sin(eta), e1)
    return [convex_hull(np.column_stack([x.ravel(), y.ravel(), z.ravel()]))]


def dumbbell(p) -> Pieces:
    L, r, R = p["bar_length"], p["bar_radius"], p["end_radius"]
    ball = _unit_sphere_points() * R
    bar = _frustum(r, r, -L / 2, L / 2)
    bar.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    return [bar, convex_hull(ball + [-L / 2, 0, 0]), convex_hull(ball + [L / 2, 0, 0])]


def cross(p) -> Pieces:
    a, w, t = p["arm_length"], p["arm_width"], p["thickness"]
    return [_box([-a / 2, -w / 2, 0], [a / 2, w / 2, t]), _box([-w / 2, -a / 2, 0], [w / 2, a / 2, t])]


# family -> (builder, {parameter: (low, high)}), metres unless named otherwise.
FAMILIES: dict[str, tuple[Callable[[dict], Pieces], dict[str, tuple[float, float]]]] = {
    "box": (box, {"x": (0.03, 0.08), "y": (0.04, 0.11), "z": (0.05, 0.18)}),
    "can": (can, {"radius": (0.02, 0.045), "height": (0.04, 0.18)}),
    "sphere": (sphere, {"radius": (0.025, 0.045)}),
    "ellipsoid": (ellipsoid, {"a": (0.02, 0.04), "b": (0.025, 0.05), "c": (0.03, 0.08)}),
    "capsule": (capsule, {"radius": (0.015, 0.035), "length": (0.03, 0.11)}),
    "frustum": (frustum, {"r_bottom": (0.03, 0.045), "r_top": (0.012, 0.03), "height": (0.05, 0.15)}),
    "torus": (torus, {"major_radius": (0.035, 0.065), "tube_radius": (0.009, 0.018)}),
    "bottle": (
        bottle,
        {
            "body_radius": (0.025, 0.04),
            "body_height": (0.07, 0.12),
            "shoulder_height": (0.015, 0.035),
            "neck_radius": (0.01, 0.015),
            "neck_height": (0.015, 0.03),
        },
    ),
    "mug": (
        mug,
        {
            "radius": (0.035, 0.045),
            "height": (0.08, 0.11),
            "wall": (0.004, 0.007),
            "handle_radius": (0.022, 0.03),
            "handle_bar": (0.008, 0.012),
        },
    ),
    "bowl": (bowl, {"radius": (0.06, 0.09), "wall": (0.004, 0.007), "rim_angle_deg": (60.0, 80.0)}),
    "l_bracket": (
        l_bracket,
        {"leg_x": (0.05, 0.14), "leg_z": (0.05, 0.14), "width": (0.02, 0.05), "thickness": (0.008, 0.02)},
    ),
    "hammer": (
        hammer,
        {
            "handle_length": (0.11, 0.16),
            "handle_radius": (0.01, 0.016),
            "head_length": (0.06, 0.1),
            "head_section": (0.02, 0.03),
        },
    ),
    "prism": (prism, {"sides": (3, 8), "circumradius": (0.02, 0.045), "height": (0.04, 0.17)}),
    "superquadric": (
        superquadric,
        {"a": (0.02, 0.04), "b": (0.025, 0.05), "c": (0.03, 0.08), "e1": (0.3, 1.0), "e2": (0.3, 1.0)},
    ),
    "dumbbell": (dumbbell, {"bar_length": (0.06, 0.12), "bar_radius": (0.008, 0.014), "end_radius": (0.018, 0.03)}),
    "cross": (cross, {"arm_length": (0.06, 0.15), "arm_width": (0.015, 0.03), "thickness": (0.01, 0.03)}),
}


def names() -> list[str]:
    return sorted(f"{family}_{k:02d}" for family in FAMILIES for k in range(INSTANCES_PER_FAMILY))


def category(name: str) -> str:
    return _parse(name)[0]


def _parse(name: str) -> tuple[str, int]:
    family, _, k = name.rpartition("_")
    if family not in FAMILIES or not k.isdigit():
        raise ObjectError(f"object '{SOURCE}/{name}': not a procedural family instance '<family>_<k>'")
    return family, int(k)


def parameters(name: str) -> dict[str, float]:
    """The family parameters of instance `name` (see the module docstring for the rule)."""
    family, k = _parse(name)
    spec = FAMILIES[family][1]
    rng = np.random.default_rng([zlib.crc32(family.encode()), k])
    params = {}
    for key, (low, high) in spec.items():
        value = (low + high) / 2 if k == 0 else rng.uniform(low, high)
        params[key] = round(value) if isinstance(low, int) else float(value)
    return params


def source_hash(name: str) -> str:
    payload = json.dumps({"name": name, "parameters": parameters(name), "sections": SECTIONS, "overlap": OVERLAP})
    return hashlib.sha256(payload.encode()).hexdigest()


def build(name: str) -> RawObject:
    family, _ = _parse(name)
    params = parameters(name)
    pieces = FAMILIES[family][0](params)
    return RawObject(union(pieces), pieces, {"family": family, "parameters": params})

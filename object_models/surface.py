"""Surface point clouds: dense area-weighted samples thinned by farthest-point sampling."""

import numpy as np
import trimesh

N_POINTS = 1024
N_DENSE = 16384


def sample_surface(
    mesh: trimesh.Trimesh, count: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """`count` area-weighted surface points (count,3) and their faces' unit normals."""
    area = mesh.area_faces
    faces = rng.choice(len(area), size=count, p=area / area.sum())
    r1, r2 = rng.random((2, count))
    flip = r1 + r2 > 1.0
    r1[flip], r2[flip] = 1.0 - r1[flip], 1.0 - r2[flip]
    a, b, c = (mesh.triangles[faces, i] for i in range(3))
    points = a + r1[:, None] * (b - a) + r2[:, None] * (c - a)
    return points, mesh.face_normals[faces]


def farthest_point_indices(points: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of `count` points chosen greedily, each farthest from those chosen before."""
    chosen = np.empty(count, dtype=int)
    chosen[0] = rng.integers(len(points))
    distance_sq = np.sum((points - points[chosen[0]]) ** 2, axis=1)
    for i in range(1, count):
        chosen[i] = int(np.argmax(distance_sq))
        np.minimum(distance_sq, np.sum((points - points[chosen[i]]) ** 2, axis=1), out=distance_sq)
    return chosen


def surface_cloud(
    mesh: trimesh.Trimesh, rng: np.random.Generator, count: int = N_POINTS
) -> tuple[np.ndarray, np.ndarray]:
    """(points (count,3), unit outward normals (count,3)) spread evenly over the surface."""
    points, normals = sample_surface(mesh, max(N_DENSE, count), rng)
    keep = farthest_point_indices(points, count, rng)
    return points[keep], normals[keep]

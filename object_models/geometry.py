"""Mesh helpers shared by the sources: convex hulls, exact unions, edge diagnostics.

Both hulls and unions come from manifold3d, whose output is always a closed 2-manifold;
its vertex list is kept as it is (no merging by position), since two distinct vertices
may share a position where solids touch in a point.
"""

import manifold3d
import numpy as np
import trimesh


def _to_manifold(mesh: trimesh.Trimesh) -> manifold3d.Manifold:
    solid = manifold3d.Manifold(
        manifold3d.Mesh64(
            vert_properties=np.array(mesh.vertices, dtype=np.float64, order="C"),
            tri_verts=np.array(mesh.faces, dtype=np.uint64, order="C"),
        )
    )
    if solid.status() != manifold3d.Error.NoError:
        raise ValueError(f"mesh is not a closed manifold ({solid.status().name})")
    return solid


def _to_trimesh(solid: manifold3d.Manifold) -> trimesh.Trimesh:
    out = solid.to_mesh64()
    return trimesh.Trimesh(np.asarray(out.vert_properties)[:, :3], np.asarray(out.tri_verts), process=False)


def convex_hull(points: np.ndarray) -> trimesh.Trimesh:
    """The convex hull of `points` (N,3) as a closed, outward-wound mesh."""
    return _to_trimesh(manifold3d.Manifold.hull_points(np.array(points, dtype=np.float64, order="C")))


def dilated_hull(points: np.ndarray, delta: float) -> trimesh.Trimesh:
    """The convex hull of `points` grown by `delta` (m): the hull of points + delta * (+-x, +-y, +-z).

    Every face moves out by between delta/sqrt(3) and delta, so pieces that only touch
    (as the pieces of a convex decomposition do) overlap and fuse in a union.
    """
    tips = delta * np.vstack([np.eye(3), -np.eye(3)])
    return convex_hull((np.asarray(points, dtype=float)[:, None, :] + tips).reshape(-1, 3))


def union(meshes: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    """The exact boolean union of closed meshes, as one watertight mesh."""
    return _to_trimesh(manifold3d.Manifold.batch_boolean([_to_manifold(m) for m in meshes], manifold3d.OpType.Add))


def edge_defects(mesh: trimesh.Trimesh) -> tuple[int, int]:
    """(open edges, non-manifold edges): edges used by one face, and by more than two."""
    counts = np.unique(mesh.edges_sorted, axis=0, return_counts=True)[1]
    return int(np.sum(counts == 1)), int(np.sum(counts > 2))

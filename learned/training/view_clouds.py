"""The clouds a training object is drawn with: its whole surface, or what a camera above a table
saw of it (one view, or two fused), in the cloud frame K that inference uses.

A camera sees an object's near side, and `learned.points.free_space.seen_centre` puts K behind
the views' centroids; a cloud from views is therefore given in that K, with its grasps moved
into K too, and keeps only the grasps whose palm anchor it saw (a seen cloud point within
``seen_radius`` of it): the anchor field of a view has no points on the unseen side to anchor
a palm at. Where2Grasp scores each cloud as it scores the cloud at inference, in K.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import torch

from hand_models import grasp_to_transform
from learned.datasets.view_shards import ViewShard
from learned.points.free_space import behind_view


@dataclasses.dataclass(frozen=True)
class TrainingCloud:
    """One cloud of an object in its frame K: points and normals (N, 3), Where2Grasp's scores
    (N,), ``rows`` (G',) of the object's successful grasps whose anchor the cloud holds, with
    each one's anchor point index (G',), and p_OK (3,) (zero for the whole surface, K = O)."""

    points_K: np.ndarray
    normals_K: np.ndarray
    scores: np.ndarray
    rows: np.ndarray
    anchors: np.ndarray
    p_OK: np.ndarray


def palm_anchors_O(q: np.ndarray, p_HA: np.ndarray) -> np.ndarray:
    """Each grasp's palm anchor point p_OA = X_OH p_HA (G, 3)."""
    X_OH, _ = grasp_to_transform(torch.from_numpy(np.asarray(q, dtype=np.float64)))
    return (X_OH[:, :3, :3] @ torch.from_numpy(p_HA) + X_OH[:, :3, 3]).numpy()


def nearest_points(points: np.ndarray, p_OA: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per anchor point (G, 3), the index of the nearest of ``points`` (N, 3) and its distance."""
    distance = np.linalg.norm(p_OA[:, None] - points[None], axis=-1)
    nearest = distance.argmin(axis=1)
    return nearest, distance[np.arange(len(p_OA)), nearest]


def whole_cloud(points_O: np.ndarray, normals_O: np.ndarray, scores: np.ndarray, p_OA: np.ndarray) -> TrainingCloud:
    """The object's whole surface cloud, K = O, with every grasp."""
    return TrainingCloud(points_O, normals_O, scores, np.arange(len(p_OA)), nearest_points(points_O, p_OA)[0],
                         np.zeros(3))


def view_clouds(shard: ViewShard, p_OA: np.ndarray, score, offset: float, seen_radius: float
                ) -> tuple[tuple[TrainingCloud, ...], tuple[TrainingCloud, ...]]:
    """(the one-view clouds, the two-view clouds) of an object's cached views: each view alone,
    and each pair fused, their points together (a draw takes a random subset of a cloud, as of
    the whole surface); K behind the views' centroids by ``offset`` of their shadow depths, as
    at inference (`diagrams.station.cameras.capture_views`, `cloud_frame`); ``score(points_K)``
    gives Where2Grasp's scores. A cloud that saw no grasp's anchor is left out."""
    a = shard.arrays
    points, normals = a["points_O"].astype(float), a["normals_O"].astype(float)

    def cloud(views: tuple[int, ...]) -> TrainingCloud | None:
        index = list(views)
        p_OK = behind_view(a["p_OS"][index], a["p_OC"][index], a["shadow_depth"][index], offset).mean(axis=0)
        cloud_O, cloud_normals = points[index].reshape(-1, 3), normals[index].reshape(-1, 3)
        nearest, distance = nearest_points(cloud_O, p_OA)
        rows = np.flatnonzero(distance <= seen_radius)
        if not len(rows):
            return None
        points_K = cloud_O - p_OK
        return TrainingCloud(points_K, cloud_normals, score(points_K), rows, nearest[rows], p_OK)

    views = range(len(points))
    one = tuple(c for c in (cloud((i,)) for i in views) if c is not None)
    two = tuple(c for c in (cloud(pair) for pair in itertools.combinations(views, 2)) if c is not None)
    return one, two


def drawn_cloud(whole: TrainingCloud, views: tuple[tuple[TrainingCloud, ...], tuple[TrainingCloud, ...]],
                view_fraction: float, rng: np.random.Generator) -> TrainingCloud:
    """The cloud of one draw: with Pr ``view_fraction`` one of the view clouds (one view or two,
    even odds where both exist), else the whole surface; an object without view clouds draws
    nothing from ``rng``."""
    one, two = views
    if not (one or two):
        return whole
    if rng.random() >= view_fraction:
        return whole
    pool = one if not two or (one and rng.random() < 0.5) else two
    return pool[rng.integers(len(pool))]

"""A method's ranked grasps for one object, as every run asks for them."""

from __future__ import annotations

from diagrams.methods.interface import GraspRequest, RankedGrasps
from diagrams.methods.registry import make_method
from diagrams.runs.objects import object_rng
from hand_models import HandSpec
from learned.threads import torch_threads
from object_models import ObjectAsset


def propose_grasps(method: str, asset: ObjectAsset, hand: HandSpec, candidates: int, grasps: int,
                   seed: int) -> RankedGrasps:
    """The ranked grasps of the registered method ``method`` for one object, from the object's
    own generator (`object_rng`), so a run and its resume propose the same grasps. Torch runs
    on one thread: a worker per core, and results that do not depend on the thread count."""
    request = GraspRequest(asset.points_O, asset.normals_O, asset, hand, candidates, grasps,
                           object_rng(seed, asset.id))
    with torch_threads(1):
        return make_method(method).propose(request)

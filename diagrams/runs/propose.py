"""A method's ranked grasps for one object, as every run asks for them: the request the
fair-comparison rule allows, and exactly G grasps back."""

from __future__ import annotations

from tqdm import tqdm

from diagrams.methods.interface import GraspMethod, GraspRequest, ObjectGeometry, RankedGrasps
from diagrams.methods.registry import make_method
from diagrams.protocol.verifier import GraspVerifier
from diagrams.runs.objects import object_rng
from diagrams.runs.parallel import listening, report_progress
from diagrams.station.config import StationConfig
from hand_models import HandSpec
from learned.threads import torch_threads
from object_models import ObjectAsset


def grasp_request(method: GraspMethod, asset: ObjectAsset, hand: HandSpec, config: StationConfig,
                  candidates: int, grasps: int, seed: int) -> GraspRequest:
    """The request ``method`` gets for one object: its cloud, the budget, G, the object's own
    generator (`object_rng`, so a run and its resume propose the same grasps), a phase 1-3
    verifier (whose settle-closes are reported as the running task's progress), and the SDF only
    when the method declares ``needs_geometry``."""
    geometry = ObjectGeometry(asset.sdf) if method.needs_geometry else None
    return GraspRequest(asset.points_O, asset.normals_O, hand, candidates, grasps, object_rng(seed, asset.id),
                        GraspVerifier(hand, asset, config, report_progress), geometry)


def propose_grasps(method: str | GraspMethod, asset: ObjectAsset, hand: HandSpec, config: StationConfig,
                   candidates: int, grasps: int, seed: int) -> tuple[RankedGrasps, dict[str, int]]:
    """The ranked grasps of ``method`` (a registered name, or an instance) for one object and
    the verifier's counts (`checked_proposal`)."""
    instance = make_method(method) if isinstance(method, str) else method
    request = grasp_request(instance, asset, hand, config, candidates, grasps, seed)
    return checked_proposal(instance, request), request.verifier.counts


def propose_with_progress(method: str | GraspMethod, asset: ObjectAsset, hand: HandSpec, config: StationConfig,
                          candidates: int, grasps: int, seed: int) -> tuple[RankedGrasps, dict[str, int]]:
    """`propose_grasps` in this process with a bar that counts the candidates verified by
    settle-close (shown once the first one is done, for methods that verify)."""
    with tqdm(unit="verified", desc="settle-close", total=candidates, delay=0.5, leave=False) as bar, \
            listening(bar.update):
        return propose_grasps(method, asset, hand, config, candidates, grasps, seed)


def checked_proposal(method: GraspMethod, request: GraspRequest) -> RankedGrasps:
    """``method``'s answer to ``request``, with torch on one thread (a worker per core, and
    results that do not depend on the thread count); anything but ``request.num_grasps``
    ranked grasps is a ValueError."""
    with torch_threads(1):
        ranked = method.propose(request)
    name = getattr(method, "name", type(method).__name__)
    if not isinstance(ranked, RankedGrasps):
        raise ValueError(f"method '{name}' returned a {type(ranked).__name__}, not RankedGrasps")
    if len(ranked.q) != request.num_grasps:
        raise ValueError(f"method '{name}' returned {len(ranked.q)} grasps for G = {request.num_grasps}")
    return ranked

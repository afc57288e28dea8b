"""How well the cloud's pre-check stand-in (`CloudPreCheck`) agrees with the protocol's pre-check on
the object model, for each sign of the cloud's signed distance: the nearest point's tangent
plane (`CloudDistance`) and the winding number farther than `WINDING_NEAR` off
(`WindingDistance`, the stand-in's).

    python benchmarks/stand_in_agreement.py [--split selection] [--objects 39] [--candidates 64] [--seed 0]

Per object: palm-diffusion's candidate budget from the whole surface cloud, as it proposes
from a cloud alone (the same seeds as ``palmgrasp eval``). Printed per sign: the candidates that
pass the stand-in (at the protocol's bound less `STAND_IN_MARGIN`), those of them that fail the
model's pre-check (5 mm), those that pass the model's, and the share of the hand's capsule
sphere centres whose sign differs from the object's SDF; then each object where the two signs
pass different numbers. Choose on ``--split selection``, never on unseen or report objects.
"""

import argparse
import dataclasses

import numpy as np
import torch

from diagrams.methods.grasp_projection import CloudPreCheck, cloud_projection
from diagrams.methods.registry import make_method
from diagrams.protocol.precheck import PreCheck
from diagrams.runs.objects import benchmark_objects, worker_context
from diagrams.runs.propose import grasp_request
from diagrams.station.config import load_station_config
from hand_models import grasp_to_transform
from learned.threads import torch_threads
from object_models.sdf_torch import TorchSdf

SIGNS = ("tangent plane", "winding number")


def _stand_ins(hand, asset, protocol) -> dict[str, CloudPreCheck]:
    return {"tangent plane": CloudPreCheck(cloud_projection(hand, asset.points_O, asset.normals_O), protocol),
            "winding number": CloudPreCheck.of_cloud(hand, asset.points_O, asset.normals_O, protocol)}


def _sign_errors(stand_in: CloudPreCheck, sdf: TorchSdf, q: np.ndarray) -> float:
    """The share of the sphere centres of grasps q whose stand-in sign differs from the SDF's."""
    projection = stand_in.projection
    X_OH, theta = grasp_to_transform(torch.as_tensor(q).to(projection.points_O))
    X_OL = projection.kinematics.link_poses(X_OH, theta)
    centres = projection.geometry.sphere_centres(X_OL)
    truth = sdf.query(centres.reshape(1, -1, 3)).reshape(centres.shape[:-1])
    return float(((projection.distance.query(centres) < 0) != (truth < 0)).double().mean())


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--split", choices=("unseen", "report", "selection"), default="selection")
    parser.add_argument("--objects", type=int, default=39)
    parser.add_argument("--candidates", type=int, default=64)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    library, hand = worker_context()
    config = load_station_config()
    method = make_method("palm-diffusion")
    totals = {sign: np.zeros(4) for sign in SIGNS}  # passed, of them failing the model's, passing it, sign errors
    differing = []
    ids = benchmark_objects(args.split, args.objects, args.seed)
    for object_id in ids:
        asset = library.load(object_id)
        request = grasp_request(method, asset, hand, config, args.candidates, args.candidates, args.seed)
        with torch_threads(1):
            q = method.propose(dataclasses.replace(request, verifier=None)).q
            model = PreCheck.of_object(hand, asset, config).passes(q)
            sdf = TorchSdf.from_grid(asset.sdf, name=asset.id)
            counts = {}
            for sign, stand_in in _stand_ins(hand, asset, config.protocol).items():
                passed = stand_in.passes(q)
                counts[sign] = int(passed.sum())
                totals[sign] += [passed.sum(), (passed & ~model).sum(), (passed & model).sum(),
                                 _sign_errors(stand_in, sdf, q) / len(ids)]
        if len(set(counts.values())) > 1:
            differing.append(f"  {object_id}: model {int(model.sum())}, "
                             + ", ".join(f"{sign} {n}" for sign, n in counts.items()))
    print(f"{args.split}: {len(ids)} objects, {args.candidates} candidates each from the whole surface cloud")
    for sign, (passed, false, true, errors) in totals.items():
        print(f"{sign:<15} pass the stand-in {passed:.0f}; of them fail the model's pre-check {false:.0f}, "
              f"pass it {true:.0f}; sphere centres signed wrong {100 * errors:.2f}%")
    print("objects where the signs differ (candidates passing):", *differing, sep="\n")


if __name__ == "__main__":
    main()

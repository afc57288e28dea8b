"""The shipped diffusion weights place palms like grasps: facing the object, at a standoff, on
held-out seen objects (none that trained or selected them or the shipped Where2Grasp)."""

import numpy as np
import pytest
import torch

from hand_models import HandSpec, grasp_to_transform
from hand_models.palm_anchor import palm_anchor_H
from learned.diffusion.grasp_diffusion import ANCHORED_WEIGHTS, UNANCHORED_WEIGHTS, GraspDiffusion
from learned.provenance import heldout_seen_ids
from learned.where2grasp.model import Where2Grasp
from object_models import ObjectLibrary
from object_models.sdf_torch import TorchSdf


@pytest.mark.parametrize("weights", [ANCHORED_WEIGHTS, UNANCHORED_WEIGHTS], ids=["anchored", "unanchored"])
def test_shipped_model_faces_the_object_at_a_standoff(weights):
    library = ObjectLibrary.default()
    model = GraspDiffusion.from_pretrained(weights)
    where2grasp = Where2Grasp.from_pretrained()
    object_ids = heldout_seen_ids(library, [model.provenance, where2grasp.provenance], 6, seed=0)
    p_HA = torch.from_numpy(palm_anchor_H(HandSpec.load()))
    facing, phi_A = [], []
    for object_id in object_ids:
        asset = library.load(object_id)
        scores = where2grasp.predict(asset.points_O)
        q = model.sample(asset.points_O, asset.normals_O, scores, 8, 4, torch.Generator().manual_seed(0)).q
        X_OH, _ = grasp_to_transform(q.double())
        p_OA = X_OH[:, :3, :3] @ p_HA + X_OH[:, :3, 3]
        facing.append((X_OH[:, :3, 2] * -p_OA).sum(-1) > 0)  # palmar normal towards the COM
        phi_A.append(TorchSdf.from_grid(asset.sdf, dtype=torch.float64).query(p_OA[None])[0])
    assert torch.cat(facing).double().mean() >= 0.9  # an untrained model: about 0.1
    assert torch.cat(phi_A).abs().median() < 0.02  # the palm anchor near the surface (untrained: 22-31 mm)


def test_the_object_feature_describes_the_cloud_not_its_sampling():
    model = GraspDiffusion.from_pretrained(UNANCHORED_WEIGHTS)
    library = ObjectLibrary.default()
    bottle, hammer = (library.load(i).points_O for i in ("procedural/bottle_02", "ycb/048_hammer"))
    feature = model.object_feature(bottle)
    assert feature.shape == (model.config.encoder.feature_dim,) and torch.isfinite(feature).all()
    shuffled = model.object_feature(bottle[torch.randperm(len(bottle)).numpy()])
    other = model.object_feature(hammer)
    assert (shuffled - feature).norm() < 0.2 * (other - feature).norm()
    with pytest.raises(ValueError, match="use the unanchored model"):
        GraspDiffusion.from_pretrained(ANCHORED_WEIGHTS).object_feature(bottle)
    with pytest.raises(ValueError, match="object_feature points: 3 non-finite"):
        model.object_feature(np.where(np.arange(len(bottle))[:, None] == 0, np.nan, bottle))

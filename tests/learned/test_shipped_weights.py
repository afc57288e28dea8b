"""The shipped weights load with every check and say which objects made them: none unseen."""

import pytest

from learned.completion.model import ViewCompletion
from learned.diffusion.grasp_diffusion import ANCHORED_WEIGHTS, UNANCHORED_WEIGHTS, GraspDiffusion
from learned.refiner.model import REFINER_WEIGHTS, TactileRefiner
from learned.tactile.encoder import GraphTactileEncoder, MlpTactileEncoder
from learned.where2grasp.model import DEFAULT_WEIGHTS, Where2Grasp
from object_models import ObjectLibrary


@pytest.mark.parametrize("cls, weights", [(Where2Grasp, DEFAULT_WEIGHTS), (GraspDiffusion, ANCHORED_WEIGHTS),
                                          (GraspDiffusion, UNANCHORED_WEIGHTS),
                                          (GraphTactileEncoder, GraphTactileEncoder.default_weights),
                                          (MlpTactileEncoder, MlpTactileEncoder.default_weights),
                                          (ViewCompletion, ViewCompletion.default_weights),
                                          *((TactileRefiner, d) for d in REFINER_WEIGHTS)],
                         ids=["where2grasp", "palm_diffusion", "diffusion_unanchored", "tactile_graph_encoder",
                              "tactile_mlp_encoder", "view_completion", *(d.name for d in REFINER_WEIGHTS)])
def test_shipped_weights_were_trained_and_selected_on_seen_objects_only(cls, weights):
    library = ObjectLibrary.default()
    provenance = cls.from_pretrained(weights).provenance
    assert provenance is not None
    for name in ("trained_on", "selected_on"):
        ids = getattr(provenance, name)
        assert ids, f"{weights}: {name} is empty"
        splits = {object_id: library.info(object_id).split for object_id in ids}  # an unknown id raises
        assert [i for i, split in splits.items() if split != "seen"] == [], f"{weights}: {name} holds unseen objects"
    assert not set(provenance.trained_on) & set(provenance.selected_on)

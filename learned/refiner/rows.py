"""The refiner's training and calibration rows from the tactile corpus: per simulated generator
grasp its tactile embedding z_t (the frozen encoder on its settled pressures and joint angles),
its cloud feature, and its perturbed rows scored with the signature read before the move
(see `learned.training.refiner`)."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from learned.datasets.grasp_shards import NO_PERTURBATION
from learned.diffusion.grasp_diffusion import GraspDiffusion
from learned.tactile.corpus import corpus_dataset
from learned.tactile.encoder import ENCODERS, TactileEncoder


@dataclass
class RefinerRows:
    """Critic rows (q, z_t, cloud feature, success, object index) and which of them are actor
    rows (the generator's own grasps); ``object_ids`` index the cloud features."""

    object_ids: list[str]
    q: torch.Tensor
    z_t: torch.Tensor | None
    cloud: torch.Tensor
    object_index: torch.Tensor
    success: torch.Tensor
    actor: torch.Tensor

    def subset(self, rows: torch.Tensor) -> RefinerRows:
        return RefinerRows(self.object_ids, self.q[rows], None if self.z_t is None else self.z_t[rows], self.cloud,
                           self.object_index[rows], self.success[rows], self.actor[rows])

    def features(self, rows: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None, torch.Tensor]:
        """(q, z_t, cloud feature) of ``rows``."""
        return (self.q[rows], None if self.z_t is None else self.z_t[rows], self.cloud[self.object_index[rows]])


def load_encoder(kind: str, weights: str) -> TactileEncoder | None:
    """The frozen tactile encoder of ``kind`` (its shipped weights unless ``weights``); None for ``none``."""
    if kind == "none":
        return None
    cls = ENCODERS[kind]
    return cls.from_pretrained(weights or cls.default_weights)


@torch.no_grad()
def refiner_rows(corpus, encoder: TactileEncoder | None, object_feature, splits=("seen",)) -> RefinerRows:
    """The rows of the module doc from the dataset directories ``corpus``; ``object_feature``
    maps an object id to its cloud feature."""
    dataset = corpus_dataset(corpus, splits)
    c = dataset.columns(("q", "grasp_index", "success", "simulated", "pressure", "joint_angles", "object_index"))
    generated = torch.from_numpy(dataset.perturbation == NO_PERTURBATION)
    base = generated & c["simulated"]
    source = {(int(o), int(g)): i for i, (o, g) in enumerate(zip(c["object_index"], c["grasp_index"])) if base[i]}
    source_of = torch.tensor([source.get((int(o), int(g)), -1) for o, g in zip(c["object_index"], c["grasp_index"])])
    keep = source_of >= 0  # a base row with a signature, or a perturbation of one
    rows = source_of[keep]
    z_t = None
    if encoder is not None:
        if torch.isnan(c["joint_angles"][base]).any():
            raise ValueError(f"tactile corpus {list(corpus)}: rows without settled joint angles; rebuild it")
        z_all = torch.zeros(len(base), encoder.config.z_dim)
        index = torch.nonzero(base).flatten()
        for chunk in index.split(2048):
            z_all[chunk] = encoder(c["pressure"][chunk], c["joint_angles"][chunk])
        z_t = z_all[rows]
    cloud = torch.stack([torch.as_tensor(object_feature(oid), dtype=torch.float32) for oid in dataset.object_ids])
    return RefinerRows(dataset.object_ids, c["q"][keep], z_t, cloud, c["object_index"][keep], c["success"][keep],
                       generated[keep])


def cloud_features(diffusion: GraspDiffusion, library):
    """object id -> the shipped unanchored model's cloud feature of the library's object."""
    return lambda object_id: diffusion.object_feature(library.load(object_id).points_O)

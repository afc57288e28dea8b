"""The tactile corpus (``make tactile-corpus``) as signatures, and the seeded split of its
objects that the tactile encoder and the refiner share (both train on the same objects and
are selected on the same held-out ones)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from learned.datasets.grasp_dataset import GraspDataset

DEFAULT_CORPUS = ("runs/tactile/seen",)
BUILD_HINT = "the default corpus is built by `make tactile-corpus`"
SIGNATURE_FIELDS = ("pressure", "joint_angles", "contact_wrenches")


@dataclass
class Signatures:
    """Signatures of some objects' simulated rows: pressure (N, T), joint_angles (N, 20),
    contact_wrenches (N, 16, 6), and the rows' grasps q (N, 29), success (N,) and
    object_index (N,) into ``object_ids``."""

    object_ids: list[str]
    pressure: torch.Tensor
    joint_angles: torch.Tensor
    contact_wrenches: torch.Tensor
    q: torch.Tensor
    success: torch.Tensor
    object_index: torch.Tensor

    def of_objects(self, ids) -> Signatures:
        """The rows of the objects ``ids`` (re-indexed)."""
        keep_ids = [oid for oid in self.object_ids if oid in set(ids)]
        old = torch.tensor([self.object_ids.index(oid) for oid in keep_ids], dtype=torch.long)
        rows = torch.isin(self.object_index, old)
        new_index = torch.full((len(self.object_ids),), -1, dtype=torch.long)
        new_index[old] = torch.arange(len(old))
        return Signatures(keep_ids, self.pressure[rows], self.joint_angles[rows], self.contact_wrenches[rows],
                          self.q[rows], self.success[rows], new_index[self.object_index[rows]])


def read_signatures(corpus, splits=("seen",)) -> Signatures:
    """The simulated rows of the dataset directories ``corpus`` (objects of ``splits``)."""
    dataset = corpus_dataset(corpus, splits)
    columns = dataset.columns((*SIGNATURE_FIELDS, "q", "success", "simulated", "object_index"))
    rows = columns["simulated"]
    if not rows.any():
        raise ValueError(f"tactile corpus {list(corpus)}: no simulated rows (every grasp failed the pre-check)")
    if torch.isnan(columns["joint_angles"][rows]).any():
        raise ValueError(f"tactile corpus {list(corpus)}: rows without settled joint angles (a schema v2 build); "
                         f"rebuild it with `make tactile-corpus`")
    return Signatures(dataset.object_ids, *(columns[k][rows] for k in (*SIGNATURE_FIELDS, "q", "success",
                                                                       "object_index")))


def corpus_dataset(corpus, splits=("seen",)) -> GraspDataset:
    """The rows of the corpus's dataset directories (objects of ``splits``)."""
    return GraspDataset([Path(p) for p in corpus], splits=splits, build_hint=BUILD_HINT)


def split_objects(object_ids: list[str], val_fraction: float, seed: int) -> tuple[list[str], list[str]]:
    """(training ids, validation ids): a seeded pick of ``val_fraction`` of the objects, at
    least one; fewer than two objects, or a fraction that leaves none to train on, cannot be
    split (a ValueError)."""
    if len(object_ids) < 2:
        raise ValueError(f"tactile corpus: {len(object_ids)} object(s) with simulated grasps; at least 2 are "
                         f"needed, one to train on and one to select on ({BUILD_HINT})")
    n_val = max(1, int(round(val_fraction * len(object_ids))))
    if n_val >= len(object_ids):
        raise ValueError(f"tactile corpus: val_fraction {val_fraction} of {len(object_ids)} objects holds out "
                         f"{n_val}, leaving none to train on")
    order = np.random.default_rng(seed + 1).permutation(len(object_ids))
    return sorted(object_ids[i] for i in order[n_val:]), sorted(object_ids[i] for i in order[:n_val])

"""A torch ``Dataset`` over one or more built grasp datasets (directories of HDF5 shards).

All shards are read into memory at construction (a shard is one object's grasps; the
corpus is a few hundred MB at most). Item ``i`` is a dict of tensors: ``q`` (29,),
``success`` (), ``simulated`` (), ``pressure`` (T,), ``n_O`` (T, 3), ``contact_wrenches``
(16, 6), ``penetration`` () and ``object_index`` () into ``object_ids``.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from learned.grasp_shards import Shard, read_shard

SHARD_DIR = "shards"
ITEM_FIELDS = ("q", "success", "simulated", "pressure", "n_O", "contact_wrenches", "penetration")


def shard_paths(root: Path) -> list[Path]:
    """The shards of a built dataset directory, sorted by name."""
    return sorted((Path(root) / SHARD_DIR).glob("*.h5"))


def read_shards(roots: Iterable[Path]) -> list[Shard]:
    """Every shard of the dataset directories ``roots``; a directory without shards is an error."""
    shards = []
    for root in roots:
        paths = shard_paths(root)
        if not paths:
            raise ValueError(f"grasp dataset '{root}': no shards under {Path(root) / SHARD_DIR}")
        shards.extend(read_shard(path) for path in paths)
    return shards


class GraspDataset(Dataset):
    """Labelled grasps of the dataset directories ``roots``.

    ``splits``: keep only objects of these splits (e.g. ``("seen",)`` for training);
    ``success_only``: keep only grasps that held.
    """

    def __init__(self, roots: Sequence[Path] | Path, splits: Sequence[str] | None = None,
                 success_only: bool = False):
        roots = [roots] if isinstance(roots, (str, Path)) else list(roots)
        shards = [s for s in read_shards(roots) if splits is None or s.attrs["split"] in splits]
        self.object_ids = sorted({s.attrs["object_id"] for s in shards})
        index_of = {oid: i for i, oid in enumerate(self.object_ids)}
        self.categories = {s.attrs["object_id"]: s.attrs["category"] for s in shards}
        columns = {name: [] for name in ITEM_FIELDS + ("object_index", "generator")}
        for shard in shards:
            keep = shard.arrays["success"] if success_only else np.ones(shard.num_grasps, bool)
            for name in ITEM_FIELDS:
                columns[name].append(shard.arrays[name][keep])
            columns["object_index"].append(np.full(int(keep.sum()), index_of[shard.attrs["object_id"]]))
            columns["generator"].extend([shard.attrs["generator"]] * int(keep.sum()))
        self.generators = columns.pop("generator")
        self._tensors = {name: torch.from_numpy(np.concatenate(parts)) if parts else torch.empty(0)
                         for name, parts in columns.items()}
        self._tensors["q"] = self._tensors["q"].float()
        self._tensors["penetration"] = self._tensors["penetration"].float()

    def __len__(self) -> int:
        return len(self._tensors["object_index"])

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        return {name: tensor[i] for name, tensor in self._tensors.items()}

    def column(self, name: str) -> torch.Tensor:
        """One field for every grasp, e.g. ``column("q")`` (len, 29)."""
        return self._tensors[name]

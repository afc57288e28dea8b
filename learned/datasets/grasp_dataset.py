"""A torch ``Dataset`` over one or more built grasp datasets (directories of HDF5 shards),
read lazily: the corpus never sits in memory whole.

Construction checks every shard (`read_shard`: schema, checksum) one at a time and keeps only
the per-row index: object, shard, row, success, simulated, perturbation kind and generator.
Item ``i`` reads its row from its shard: a dict of tensors ``q`` (29,), ``grasp_index`` ()
(the generator's rank of the grasp, or of the one a perturbed row moved), ``success`` (),
``simulated`` (), ``pressure`` (T,), ``n_O`` (T, 3), ``contact_wrenches`` (16, 6),
``joint_angles`` (20,), ``penetration`` () and ``object_index`` () into ``object_ids``.
`columns` reads chosen fields of every row, shard by shard, for a trainer that wants them
as arrays.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from learned.datasets.grasp_shards import NO_PERTURBATION, Shard, read_shard, read_shard_fields

SHARD_DIR = "shards"
ITEM_FIELDS = ("q", "grasp_index", "success", "simulated", "pressure", "n_O", "contact_wrenches", "joint_angles",
               "penetration")
_FLOAT_FIELDS = ("q", "penetration", "joint_angles")  # stored as f8 or f4, served as float32


def shard_paths(root: Path) -> list[Path]:
    """The shards of a built dataset directory, sorted by name."""
    return sorted((Path(root) / SHARD_DIR).glob("*.h5"))


def dataset_shard_paths(roots: Iterable[Path], build_hint: str = "") -> list[Path]:
    """The shards of every dataset directory in ``roots``; a directory without shards is an
    error, which ends with ``build_hint`` (how to build the missing dataset) when given."""
    paths = []
    for root in roots:
        found = shard_paths(root)
        if not found:
            hint = f" ({build_hint})" if build_hint else ""
            raise ValueError(f"grasp dataset '{root}': no shards under {Path(root) / SHARD_DIR}{hint}")
        paths.extend(found)
    return paths


def read_shards(roots: Iterable[Path]) -> list[Shard]:
    """Every shard of the dataset directories ``roots``, whole (for small datasets and tests)."""
    return [read_shard(path) for path in dataset_shard_paths(roots)]


class GraspDataset(Dataset):
    """Labelled rows of the dataset directories ``roots`` (see the module doc).

    ``splits``: keep only objects of these splits (e.g. ``("seen",)`` for training);
    ``success_only``: keep only rows that held; ``perturbed``: keep the perturbed rows too
    (else only the generator's grasps); ``build_hint``: how to build a missing dataset, for
    the error. ``object_ids``, ``categories`` (id -> category), ``generators`` (per row) and
    ``perturbation`` (per row, the kind or ``none``) are in memory.
    """

    def __init__(self, roots: Sequence[Path] | Path, splits: Sequence[str] | None = None,
                 success_only: bool = False, perturbed: bool = True, build_hint: str = ""):
        roots = [roots] if isinstance(roots, (str, Path)) else list(roots)
        self._paths, rows, objects, generators, kinds, success, simulated = [], [], [], [], [], [], []
        self.categories = {}
        for path in dataset_shard_paths(roots, build_hint):
            shard = read_shard(path)  # checked here, then dropped: only the index stays
            if splits is not None and shard.attrs["split"] not in splits:
                continue
            a = shard.arrays
            keep = np.ones(shard.num_grasps, bool)
            if success_only:
                keep &= a["success"]
            if not perturbed:
                keep &= a["perturbation"] == NO_PERTURBATION
            kept = np.flatnonzero(keep)
            self.categories[shard.attrs["object_id"]] = shard.attrs["category"]
            rows.append(np.stack([np.full(len(kept), len(self._paths)), kept], axis=1))
            objects.extend([shard.attrs["object_id"]] * len(kept))
            generators.extend([shard.attrs["generator"]] * len(kept))
            kinds.append(a["perturbation"][kept])
            success.append(a["success"][kept])
            simulated.append(a["simulated"][kept])
            self._paths.append(path)
        self.object_ids = sorted(self.categories)
        index_of = {oid: i for i, oid in enumerate(self.object_ids)}
        self._rows = np.concatenate(rows) if rows else np.zeros((0, 2), np.int64)  # (shard, row) per item
        self.generators = generators
        self.perturbation = np.concatenate(kinds) if kinds else np.zeros(0, object)
        self._index = {"object_index": torch.tensor([index_of[o] for o in objects], dtype=torch.long),
                       "success": torch.from_numpy(np.concatenate(success) if success else np.zeros(0, bool)),
                       "simulated": torch.from_numpy(np.concatenate(simulated) if simulated else np.zeros(0, bool))}

    def __len__(self) -> int:
        return len(self._rows)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        shard, row = self._rows[i]
        arrays = read_shard_fields(self._paths[shard], ITEM_FIELDS, np.array([row]))
        item = {name: _tensor(name, values[0]) for name, values in arrays.items()}
        item["object_index"] = self._index["object_index"][i]
        return item

    def column(self, name: str) -> torch.Tensor:
        """One field for every row, e.g. ``column("q")`` (len, 29)."""
        return self.columns((name,))[name]

    def columns(self, names: Sequence[str]) -> dict[str, torch.Tensor]:
        """The fields ``names`` (of `ITEM_FIELDS` or ``object_index``) for every row, read shard
        by shard: only these fields are held."""
        unknown = [n for n in names if n not in ITEM_FIELDS and n not in self._index]
        if unknown:
            raise ValueError(f"grasp dataset: unknown fields {unknown} (expected {list(ITEM_FIELDS)} or object_index)")
        stored = [n for n in names if n not in self._index]
        parts = {name: [] for name in stored}
        for shard in range(len(self._paths)):
            rows = self._rows[self._rows[:, 0] == shard, 1]
            if stored and len(rows):
                for name, values in read_shard_fields(self._paths[shard], stored, rows).items():
                    parts[name].append(values)
        out = {name: _tensor(name, np.concatenate(values)) if values else torch.empty(0)
               for name, values in parts.items()}
        out.update({name: self._index[name] for name in names if name in self._index})
        return out


def _tensor(name: str, values: np.ndarray) -> torch.Tensor:
    tensor = torch.from_numpy(np.array(values))
    return tensor.float() if name in _FLOAT_FIELDS else tensor

"""Which objects a run takes, and each object's own seeds: the same on every run and resume."""

from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np

from hand_models import HandSpec
from learned.shipped import shipped_holdout
from object_models import ObjectLibrary
from object_models.library import seeded_pick
from object_models.user_mesh import UserMeshes


def select_objects(library: ObjectLibrary, split: str, count: int, seed: int) -> list[str]:
    """``count`` ids of ``split``, a seeded shuffle of the sorted ids (stable across runs)."""
    ids = library.ids(split=split)
    if count > len(ids):
        raise ValueError(f"--objects {count}: the '{split}' split has only {len(ids)} objects")
    return seeded_pick(ids, count, seed)


def benchmark_objects(split: str, count: int, seed: int) -> list[str]:
    """The objects of a benchmark's ``--split``: ``unseen`` (the seeded choice `select_objects`
    makes, as ``palmgrasp eval --split unseen`` does), or the first ``count`` of the seen split's
    ``report`` or ``selection`` holdout (`learned.shipped.shipped_holdout`, which refuses a
    holdout a shipped model trained or was selected on)."""
    if split in ("report", "selection"):
        return list(shipped_holdout(split, count))
    if split != "unseen":
        raise ValueError(f"--split '{split}': expected unseen, report or selection")
    return select_objects(ObjectLibrary.default(), "unseen", count, seed)


def object_seed(seed: int, object_id: str) -> list[int]:
    """The seed sequence of one object's candidates: the run's seed and a hash of the id."""
    return [seed, zlib.crc32(object_id.encode())]


def object_rng(seed: int, object_id: str) -> np.random.Generator:
    """The generator of one object's candidates: the same on every run and every resume."""
    return np.random.default_rng(object_seed(seed, object_id))


_WORKER_CACHE: dict = {}


def worker_context(objects_dir: str | None = None) -> tuple[ObjectLibrary | UserMeshes, HandSpec]:
    """The objects (the library, or with ``objects_dir`` the mesh files in it) and the hand,
    loaded once per worker process; either one's ``load(object_id)`` gives the asset."""
    if "hand" not in _WORKER_CACHE:
        _WORKER_CACHE["hand"] = HandSpec.load()
    key = ("objects", objects_dir)
    if key not in _WORKER_CACHE:
        _WORKER_CACHE[key] = ObjectLibrary.default() if objects_dir is None else UserMeshes(Path(objects_dir))
    return _WORKER_CACHE[key], _WORKER_CACHE["hand"]

"""Which objects a run takes, and each object's own seeds: the same on every run and resume."""

from __future__ import annotations

import zlib

import numpy as np

from hand_models import HandSpec
from object_models import ObjectLibrary


def select_objects(library: ObjectLibrary, split: str, count: int, seed: int) -> list[str]:
    """``count`` ids of ``split``, a seeded shuffle of the sorted ids (stable across runs)."""
    ids = library.ids(split=split)
    if count > len(ids):
        raise ValueError(f"--objects {count}: the '{split}' split has only {len(ids)} objects")
    order = np.random.default_rng(seed).permutation(len(ids))[:count]
    return [ids[i] for i in order]


def object_seed(seed: int, object_id: str) -> list[int]:
    """The seed sequence of one object's candidates: the run's seed and a hash of the id."""
    return [seed, zlib.crc32(object_id.encode())]


def object_rng(seed: int, object_id: str) -> np.random.Generator:
    """The generator of one object's candidates: the same on every run and every resume."""
    return np.random.default_rng(object_seed(seed, object_id))


_WORKER_CACHE: dict = {}


def worker_context() -> tuple[ObjectLibrary, HandSpec]:
    """The object library and the hand, loaded once per worker process."""
    if "library" not in _WORKER_CACHE:
        _WORKER_CACHE.update(library=ObjectLibrary.default(), hand=HandSpec.load())
    return _WORKER_CACHE["library"], _WORKER_CACHE["hand"]

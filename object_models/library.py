"""ObjectLibrary: ids, categories and splits from the frozen split file; assets from the cache."""

import difflib
import logging
from pathlib import Path

import numpy as np
from tqdm import tqdm

from object_models import processing
from object_models import split as split_file
from object_models.asset import ObjectAsset
from object_models.cache import AssetCache, default_cache_root
from object_models.errors import ObjectError
from object_models.sources import SOURCES
from object_models.split import ObjectInfo

log = logging.getLogger(__name__)
SPLITS = ("seen", "unseen")


def seeded_pick(ids: list[str], count: int, seed: int) -> list[str]:
    """The first ``count`` of a shuffle of ``ids`` seeded with ``seed``: every seeded choice of
    objects (runs, benchmarks, training) is this one, so the same seed picks the same objects."""
    return [ids[i] for i in np.random.default_rng(seed).permutation(len(ids))[:count]]


class ObjectLibrary:
    """The objects of one split file; `load` processes an object on first use, then reads the cache."""

    def __init__(self, split_path: Path, cache: AssetCache):
        self._infos, self._excluded = split_file.read(split_path)
        self.cache = cache

    @classmethod
    def default(cls) -> "ObjectLibrary":
        """The frozen split file and the user cache (`$PALMGRASP_CACHE` or ~/.cache/palmgrasp)."""
        return cls(split_file.SPLIT_FILE, AssetCache(default_cache_root()))

    def ids(self, split: str | None = None) -> list[str]:
        """Sorted ids "source/name", of one split ("seen" or "unseen") or all."""
        if split not in (None, *SPLITS):
            raise ObjectError(f"unknown split '{split}' (expected one of {SPLITS} or None)")
        return sorted(i for i, info in self._infos.items() if split is None or info.split == split)

    def training_ids(self) -> list[str]:
        """The only ids training, model selection and tuning may use: the seen split."""
        return self.ids("seen")

    def info(self, object_id: str) -> ObjectInfo:
        info = self._infos.get(object_id)
        if info is not None:
            return info
        if object_id in self._excluded:
            raise ObjectError(f"object '{object_id}' is excluded from the library: {self._excluded[object_id]}")
        close = difflib.get_close_matches(object_id, self._infos, n=3)
        hint = f"; did you mean {', '.join(repr(c) for c in close)}?" if close else ""
        raise ObjectError(f"unknown object '{object_id}'{hint}")

    def load(self, object_id: str) -> ObjectAsset:
        """The processed asset of `object_id`, built into the cache if missing, stale or corrupt."""
        info = self.info(object_id)
        source = SOURCES[info.source]
        name = object_id.split("/", 1)[1]

        def build(folder: Path) -> None:
            try:
                raw = source.build(name)
            except ObjectError:
                raise
            except (ValueError, RuntimeError) as e:  # geometry libraries' failures
                raise ObjectError(f"object '{object_id}': {info.source} build failed ({e})") from e
            processing.process(object_id, raw, folder)

        entry = self.cache.get_or_build(object_id, source.source_hash(name), build)
        return ObjectAsset.read(entry, object_id, info.category, info.split)

    def prepare(self, object_ids: list[str]) -> dict[str, str]:
        """Load each object (filling the cache) with a progress bar; returns the failures' reasons."""
        failures = {}
        for object_id in tqdm(object_ids, desc="objects", unit="obj"):
            try:
                self.load(object_id)
            except ObjectError as e:
                failures[object_id] = str(e)
                log.warning("%s", e)
        return failures

"""The seen objects that training never uses, frozen in ``data/seen_holdout_v1.json``.

Two disjoint sets of seen objects, each a per-source share of the seen split:
- ``report``: the held-out seen objects every seen-split figure of a shipped model is measured
  on (the seen side of the seen-unseen gap);
- ``selection``: the objects models are chosen and tuned on.

`training_pool` is the rest of the seen split: the only objects a training corpus may hold.
Unseen objects are never in any of them. The file was written once by `make_seen_holdout`
with the objects the weights shipped before it had used excluded, so those weights have a
clean report set too.
"""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

from object_models.library import ObjectLibrary, seeded_pick

HOLDOUT_FILE = Path(__file__).parent / "data" / "seen_holdout_v1.json"
HOLDOUT_SETS = ("report", "selection")


def _per_source(library: ObjectLibrary, ids: list[str]) -> dict[str, list[str]]:
    by_source = defaultdict(list)
    for object_id in ids:
        by_source[library.info(object_id).source].append(object_id)
    return dict(sorted(by_source.items()))


def make_seen_holdout(library: ObjectLibrary, exclude: set[str], sizes: dict[str, int], seed: int) -> dict:
    """``sizes[name]`` seen objects per set, none in ``exclude``, each source's share of the
    seen split (rounded, at least one per source), a seeded pick per source."""
    seen = library.ids(split="seen")
    shares = {source: len(ids) / len(seen) for source, ids in _per_source(library, seen).items()}
    free = _per_source(library, [i for i in seen if i not in exclude])
    chosen, taken = {}, set()
    for name, size in sizes.items():
        chosen[name] = []
        for source, share in shares.items():
            pool = [i for i in free.get(source, []) if i not in taken]
            count = max(1, round(share * size))
            if count > len(pool):
                raise ValueError(f"seen holdout '{name}': {count} {source} objects asked, {len(pool)} free")
            picked = seeded_pick(pool, count, seed)
            chosen[name] += sorted(picked)
            taken.update(picked)
    return chosen


def seen_holdout(name: str) -> tuple[str, ...]:
    """The frozen ids of holdout set ``name`` ("report" or "selection")."""
    if name not in HOLDOUT_SETS:
        raise ValueError(f"seen holdout '{name}': expected one of {HOLDOUT_SETS}")
    return tuple(json.loads(HOLDOUT_FILE.read_text())[name])


def training_pool(library: ObjectLibrary, sources: tuple[str, ...] | None = None) -> list[str]:
    """The seen ids outside both holdout sets (of ``sources`` only, if given), sorted."""
    held = set().union(*(seen_holdout(name) for name in HOLDOUT_SETS))
    ids = [i for i in library.ids(split="seen") if i not in held]
    if sources is not None:
        known = {library.info(i).source for i in ids}
        unknown = sorted(set(sources) - known)
        if unknown:
            raise ValueError(f"sources {unknown}: the seen split's sources are {sorted(known)}")
        ids = [i for i in ids if library.info(i).source in sources]
    return ids

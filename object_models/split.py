"""The frozen category-level split: generated once, committed, read by the library.

    python -m object_models.split --write    # regenerates data/split_v1.json (takes seconds)

The rule (also written into the file's header):
1. Candidates: every procedural instance (16 families x 10, category = family), every YCB
   object (category from data/ycb_categories.yaml) and every usable random_urdfs blob
   (category = its k-means cluster; unusable ones are listed under "excluded" with reasons).
   Category names are global: a procedural `can` and a YCB `can` share the category `can`.
2. Unseen procedural and YCB categories: walk the categories of both sources in the order of
   a seeded permutation (`np.random.default_rng(SEED)`), never taking the demo object's
   category, and mark a category unseen when that keeps each source's unseen count within
   UNSEEN_FRACTION of its objects.
3. Unseen random_urdfs clusters: walk the clusters in a seeded permutation, marking them
   unseen until they hold at least the rest of the UNSEEN objects.
4. random_urdfs objects fill the library to TOTAL: in a seeded permutation, take the first
   ones of the unseen clusters up to UNSEEN in all, and of the seen clusters up to TOTAL.
"""

import argparse
import json
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from object_models import procedural, random_urdfs, ycb
from object_models.errors import ObjectError

SPLIT_VERSION = 1
SPLIT_FILE = Path(__file__).parent / "data" / f"split_v{SPLIT_VERSION}.json"
SEED = 20240601
TOTAL = 1000
UNSEEN = 200
UNSEEN_FRACTION = 0.2
DEFAULT_OBJECT_ID = "procedural/can_00"  # 6.5 cm diameter, 11 cm tall: the bundled demo object


@dataclass(frozen=True)
class ObjectInfo:
    """What the split file says about one object."""

    id: str
    source: str
    category: str
    split: str  # "seen" or "unseen"


def _unseen_procedural_ycb(objects: list[ObjectInfo], rng: np.random.Generator) -> set[str]:
    size = Counter(o.source for o in objects)
    per_category = {}
    for o in objects:
        per_category.setdefault(o.category, Counter())[o.source] += 1
    default_category = next(o.category for o in objects if o.id == DEFAULT_OBJECT_ID)
    unseen, count = set(), Counter()
    for category in rng.permutation(sorted(per_category)):
        if category == default_category:
            continue
        after = count + per_category[category]
        if all(after[s] <= UNSEEN_FRACTION * size[s] for s in after):
            unseen.add(str(category))
            count = after
    return unseen


def generate() -> dict:
    """The split file's content, by the rule of the module docstring."""
    rng = np.random.default_rng(SEED)
    fixed = [
        ObjectInfo(f"procedural/{n}", "procedural", procedural.category(n), "") for n in procedural.names()
    ] + [ObjectInfo(f"ycb/{n}", "ycb", c, "") for n, c in ycb.categories().items()]
    unseen = _unseen_procedural_ycb(fixed, rng)
    fixed = [ObjectInfo(o.id, o.source, o.category, "unseen" if o.category in unseen else "seen") for o in fixed]
    unseen_fixed = sum(o.split == "unseen" for o in fixed)

    descriptors, skipped = random_urdfs.scan()
    clusters = random_urdfs.cluster(descriptors)
    sizes = Counter(clusters.values())
    unseen_clusters, held = set(), 0
    for c in rng.permutation(sorted(sizes)):
        if held >= UNSEEN - unseen_fixed:
            break
        unseen_clusters.add(str(c))
        held += sizes[c]
    quota = {"unseen": UNSEEN - unseen_fixed, "seen": TOTAL - UNSEEN - (len(fixed) - unseen_fixed)}
    blobs = []
    for name in rng.permutation(sorted(clusters)):
        split = "unseen" if clusters[name] in unseen_clusters else "seen"
        if quota[split] > 0:
            quota[split] -= 1
            blobs.append(ObjectInfo(f"random_urdfs/{name}", "random_urdfs", clusters[name], split))
    objects = sorted(fixed + blobs, key=lambda o: o.id)
    _check(objects)
    return {
        "version": SPLIT_VERSION,
        "rule": __doc__.split("The rule (also written into the file's header):\n", 1)[1].strip(),
        "seed": SEED,
        "parameters": {
            "TOTAL": TOTAL,
            "UNSEEN": UNSEEN,
            "UNSEEN_FRACTION": UNSEEN_FRACTION,
            "DEFAULT_OBJECT_ID": DEFAULT_OBJECT_ID,
            "random_urdfs.NUM_CLUSTERS": random_urdfs.NUM_CLUSTERS,
            "random_urdfs.CLUSTER_SEED": random_urdfs.CLUSTER_SEED,
        },
        "generated_by": "python -m object_models.split --write",
        "counts": _counts(objects),
        "unseen_categories": sorted({o.category for o in objects if o.split == "unseen"}),
        "excluded": {f"random_urdfs/{n}": reason for n, reason in sorted(skipped.items())},
        "objects": [{"id": o.id, "source": o.source, "category": o.category, "split": o.split} for o in objects],
    }


def _counts(objects: list[ObjectInfo]) -> dict:
    return {
        f"{source}/{split}": n for (source, split), n in sorted(Counter((o.source, o.split) for o in objects).items())
    }


def _check(objects: list[ObjectInfo]) -> None:
    splits = {}
    for o in objects:
        splits.setdefault(o.category, set()).add(o.split)
    mixed = sorted(c for c, s in splits.items() if len(s) > 1)
    if mixed:
        raise ObjectError(f"split: categories in both splits: {mixed}")
    sources_unseen = {o.source for o in objects if o.split == "unseen"}
    if sources_unseen != {o.source for o in objects}:
        raise ObjectError(f"split: only sources {sorted(sources_unseen)} have unseen categories")


def dumps(content: dict) -> str:
    """JSON with the header fields indented and one line per object."""
    header = json.dumps({k: v for k, v in content.items() if k != "objects"}, indent=1)
    rows = ",\n".join("  " + json.dumps(o) for o in content["objects"])
    return f'{header[:-2]},\n "objects": [\n{rows}\n ]\n}}\n'


def read(path: Path = SPLIT_FILE) -> tuple[dict[str, ObjectInfo], dict[str, str]]:
    """(ObjectInfo by id, excluded id -> reason) from a split file."""
    try:
        data = json.loads(Path(path).read_text())
        infos = {o["id"]: ObjectInfo(o["id"], o["source"], o["category"], o["split"]) for o in data["objects"]}
        return infos, dict(data["excluded"])
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise ObjectError(f"split file '{path}': unreadable ({e})") from e


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--write", action="store_true", help=f"write {SPLIT_FILE.name} (else print the counts)")
    args = parser.parse_args()
    content = generate()
    if args.write:
        SPLIT_FILE.write_text(dumps(content))
        print(f"wrote {SPLIT_FILE}")
    print(json.dumps(content["counts"], indent=1))


if __name__ == "__main__":
    main()

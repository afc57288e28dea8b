"""The object sources by name. Each module offers `names()`, `source_hash(name)` and `build(name)`."""

from types import ModuleType

from object_models import procedural, random_urdfs, ycb

SOURCES: dict[str, ModuleType] = {m.SOURCE: m for m in (procedural, random_urdfs, ycb)}

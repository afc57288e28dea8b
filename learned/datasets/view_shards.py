"""HDF5 shards of rendered camera views: what a depth camera above a table sees of one object,
for training the diffusion models on the clouds a camera gives (`learned.training.diffusion`).

One shard holds V single views of one object, each rendered from its own direction, cropped,
its normals estimated and P points kept by farthest-point sampling, all in O
(`diagrams.station.cameras.capture_views`, written by `diagrams.runs.view_cache`):

| dataset | shape, type | holds |
| --- | --- | --- |
| ``points_O`` | (V, P, 3) f4 | the view's cloud |
| ``normals_O`` | (V, P, 3) f4 | its normals, toward the camera |
| ``p_OC`` | (V, 3) f8 | the camera's position |
| ``p_OS`` | (V, 3) f8 | the centroid of the view's cloud |
| ``shadow_depth`` | (V,) f8 | the object's assumed thickness behind the view (m, `shadow_depth_of`) |
| ``directions_O`` | (V, 3) f8 | the unit direction from O's origin to the camera |
| ``raw_points`` | (V,) i4 | the points the view gave before sampling |

Attributes: ``schema``, ``schema_version``, ``object_id``, ``build_id`` (hash of the cache's
settings) and ``checksum``, the sha256 (hex) of those attributes and every dataset's shape and
bytes in the order of the table, verified by `read_view_shard`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path

import h5py
import numpy as np

from learned.datasets.h5_files import written_atomically

SCHEMA = "palmgrasp.view_shard"
VIEW_DIR = "views"  # the shards' folder in a view cache
SCHEMA_VERSION = 1
FIELDS: dict[str, tuple[tuple, str]] = {  # name -> (trailing shape, P for the points per view; dtype)
    "points_O": (("P", 3), "f4"),
    "normals_O": (("P", 3), "f4"),
    "p_OC": ((3,), "f8"),
    "p_OS": ((3,), "f8"),
    "shadow_depth": ((), "f8"),
    "directions_O": ((3,), "f8"),
    "raw_points": ((), "i4"),
}
ATTRIBUTES = ("object_id", "build_id")


@dataclasses.dataclass(frozen=True)
class ViewShard:
    """One object's views: ``arrays`` by the names of `FIELDS`, ``attrs`` by `ATTRIBUTES`."""

    attrs: dict
    arrays: dict[str, np.ndarray]

    @property
    def num_views(self) -> int:
        return len(self.arrays["points_O"])


def view_shard_checksum(attrs: dict, arrays: dict[str, np.ndarray]) -> str:
    digest = hashlib.sha256(json.dumps({k: attrs[k] for k in ATTRIBUTES}, sort_keys=True).encode())
    for name in FIELDS:
        array = np.ascontiguousarray(arrays[name])
        digest.update(json.dumps(array.shape).encode())
        digest.update(array.tobytes())
    return digest.hexdigest()


def _check_fields(arrays: dict, name: str) -> dict[str, np.ndarray]:
    missing = [k for k in FIELDS if k not in arrays]
    if missing:
        raise ValueError(f"{name}: missing datasets {missing}")
    out = {k: np.asarray(arrays[k], dtype=dtype) for k, (_, dtype) in FIELDS.items()}
    views, points = out["points_O"].shape[:2] if out["points_O"].ndim == 3 else (None, None)
    if views is None or views == 0:
        raise ValueError(f"{name}: points_O must be (V, P, 3) with V >= 1, got shape {out['points_O'].shape}")
    for key, (trailing, _) in FIELDS.items():
        expected = (views, *(points if t == "P" else t for t in trailing))
        if out[key].shape != expected:
            raise ValueError(f"{name}: {key} has shape {out[key].shape}, expected {expected}")
        if out[key].dtype.kind == "f" and not np.all(np.isfinite(out[key])):
            raise ValueError(f"{name}: {key} holds non-finite values")
    return out


def write_view_shard(path: Path, shard: ViewShard) -> None:
    """Writes ``shard`` to ``path`` atomically (a temporary file beside it, fsynced, renamed), so
    a crash leaves no shard or a whole one."""
    name = f"view shard for '{shard.attrs.get('object_id')}'"
    arrays = _check_fields(shard.arrays, name)
    missing = [k for k in ATTRIBUTES if k not in shard.attrs]
    if missing:
        raise ValueError(f"{name}: missing attributes {missing}")
    with written_atomically(path) as f:
        f.attrs["schema"], f.attrs["schema_version"] = SCHEMA, SCHEMA_VERSION
        for key in ATTRIBUTES:
            f.attrs[key] = shard.attrs[key]
        f.attrs["checksum"] = view_shard_checksum(shard.attrs, arrays)
        for key, data in arrays.items():
            f.create_dataset(key, data=data, **({"compression": "gzip", "shuffle": True} if data.ndim > 2 else {}))


def read_view_shard(path: Path) -> ViewShard:
    """Reads and checks a view shard; a file that is not a whole, unaltered one of this schema
    is a ValueError naming it."""
    path = Path(path)
    try:
        with h5py.File(path, "r") as f:
            attrs = {key: (value.decode() if isinstance(value, bytes) else value) for key, value in f.attrs.items()}
            if attrs.get("schema") != SCHEMA or attrs.get("schema_version") != SCHEMA_VERSION:
                raise ValueError(f"view shard '{path}': not a {SCHEMA} v{SCHEMA_VERSION} file (schema "
                                 f"{attrs.get('schema')!r} v{attrs.get('schema_version')!r}); rebuild it")
            arrays = _check_fields({k: f[k][()] for k in FIELDS if k in f}, f"view shard '{path}'")
    except OSError as error:
        raise ValueError(f"view shard '{path}': not a readable HDF5 file ({error})") from error
    attrs = {k: str(attrs[k]) for k in ATTRIBUTES if k in attrs} | {"checksum": attrs.get("checksum")}
    if len(attrs) != len(ATTRIBUTES) + 1 or attrs["checksum"] != view_shard_checksum(attrs, arrays):
        raise ValueError(f"view shard '{path}': its checksum does not match its contents (altered or truncated)")
    return ViewShard({k: attrs[k] for k in ATTRIBUTES}, arrays)


def view_shard_paths(root: Path) -> list[Path]:
    """The shards of the view cache in ``root``, sorted."""
    return sorted((Path(root) / VIEW_DIR).glob("*.h5"))


def read_view_corpus(root: Path) -> dict[str, ViewShard]:
    """Every shard of the view cache in ``root``, by object id; a directory without shards is a
    ValueError naming it and the command that builds one."""
    paths = view_shard_paths(root)
    if not paths:
        raise ValueError(f"view corpus '{root}': no view shards in {Path(root) / VIEW_DIR} "
                         f"(built by `make training-views`)")
    shards = {}
    for path in paths:
        shard = read_view_shard(path)
        if shard.attrs["object_id"] in shards:
            raise ValueError(f"view corpus '{root}': two shards hold object '{shard.attrs['object_id']}'")
        shards[shard.attrs["object_id"]] = shard
    return shards

"""HDF5 shards of the physics-validated grasp + tactile dataset: schema, atomic writer, reader.

One shard holds one object's labelled grasps, in the order the generator ranked them, then
the local perturbations of some of them (rows whose ``perturbation`` is not ``none``).

Schema (``SCHEMA_VERSION`` 3), N rows, T taxels, 16 tactile links, 20 joints:

| dataset | shape, type | holds |
| --- | --- | --- |
| ``q`` | (N, 29) f8 | grasp q = (p_OH, first two columns of R_OH, 20 joint angles) |
| ``grasp_index`` | (N,) i4 | the grasp's rank in the generator's list (a perturbation: its source's) |
| ``score`` | (N,) f8 | the generator's own score (higher is better) |
| ``success`` | (N,) bool | protocol outcome of settle-close-hold (true iff ``reason`` is `success`) |
| ``reason`` | (N,) utf-8 str | outcome reason (`success`, `dropped`, `slipped`, `penetration`, ...) |
| ``displacement`` | (N,) f8 | object displacement over the hold (m); NaN when not simulated |
| ``penetration`` | (N,) f8 | deepest hand-object penetration at q (m); NaN when invalid |
| ``closed_at`` | (N,) f8 | simulated time closing ended (s); NaN when not simulated |
| ``simulated`` | (N,) bool | false when the pre-check rejected q (tactile arrays are then 0) |
| ``pressure`` | (N, T) f4 | settled taxel pressures at the end of closing (N/cm^2) |
| ``n_O`` | (N, T, 3) f4 | the surface normal each taxel presses on, in O (0 where unpressed) |
| ``contact_wrenches`` | (N, 16, 6) f4 | net contact wrench per tactile link, rows [tau_LLo_L, f_L] |
| ``cpu_s`` | (N,) f8 | core-seconds of the rollout (not part of the record's identity) |
| ``joint_angles`` | (N, 20) f4 | the hand's settled joint angles at the end of closing (0 when not simulated) |
| ``perturbation`` | (N,) utf-8 str | ``none`` (the generator's grasp) or the kind of move from ``grasp_index`` |

Attributes of the root group: ``schema``, ``schema_version``, ``build_id`` (hash of the build's
settings), ``object_id``, ``category``, ``split``, ``generator``, ``seed``, ``object_seed`` (the
generator's seed sequence for this object), ``code_version``, ``protocol_version``, and
``checksum``: the sha256 (hex) of those attributes (from ``build_id`` on, as sorted-key JSON)
and of every dataset's shape and bytes in the order of the table (a string as its length
and UTF-8 bytes), written by `write_shard` and verified by `read_shard`.

Version 3 added ``joint_angles`` and ``perturbation``. A version 2 shard (checksummed over
the fields before them) reads as version 3 with ``joint_angles`` NaN and ``perturbation``
``none``; version 1 shards are refused (rebuild them).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path

import h5py
import numpy as np

from hand_models import NUM_JOINTS, NUM_TACTILE
from learned.datasets.h5_files import written_atomically

SCHEMA = "palmgrasp.grasp_shard"
SCHEMA_VERSION = 3
READABLE_VERSIONS = (2, 3)

# name -> (trailing shape with T for the taxel count, dtype)
FIELDS: dict[str, tuple[tuple, str]] = {
    "q": ((29,), "f8"),
    "grasp_index": ((), "i4"),
    "score": ((), "f8"),
    "success": ((), "bool"),
    "reason": ((), "str"),
    "displacement": ((), "f8"),
    "penetration": ((), "f8"),
    "closed_at": ((), "f8"),
    "simulated": ((), "bool"),
    "pressure": (("T",), "f4"),
    "n_O": (("T", 3), "f4"),
    "contact_wrenches": ((NUM_TACTILE, 6), "f4"),
    "cpu_s": ((), "f8"),
    "joint_angles": ((NUM_JOINTS,), "f4"),
    "perturbation": ((), "str"),
}
# The fields of a version 2 shard (the table up to ``cpu_s``).
V2_FIELDS = tuple(FIELDS)[:tuple(FIELDS).index("cpu_s") + 1]
NO_PERTURBATION = "none"
ATTRIBUTES = ("build_id", "object_id", "category", "split", "generator", "seed", "object_seed",
              "code_version", "protocol_version")
# Fields that describe how long a record took, not what it is.
TIMING_FIELDS = ("cpu_s",)


@dataclasses.dataclass
class Shard:
    """One object's records: ``attrs`` (the root attributes) and ``arrays`` (``FIELDS``)."""

    attrs: dict
    arrays: dict[str, np.ndarray]

    @property
    def num_grasps(self) -> int:
        return len(self.arrays["q"])


def shard_name(object_id: str) -> str:
    """The file name of an object's shard: ``procedural/can_00`` -> ``procedural__can_00.h5``."""
    return object_id.replace("/", "__") + ".h5"


def write_shard(path: Path, shard: Shard) -> None:
    """Writes ``shard`` to ``path`` atomically: a temporary file beside it, fsynced, then renamed,
    so a crash leaves either no shard or a whole one."""
    _check_fields(shard.arrays, f"shard for '{shard.attrs.get('object_id')}'")
    missing = [k for k in ATTRIBUTES if k not in shard.attrs]
    if missing:
        raise ValueError(f"shard for '{shard.attrs.get('object_id')}': missing attributes {missing}")
    arrays = {name: np.asarray(shard.arrays[name], dtype=object if dtype == "str" else dtype)
              for name, (_, dtype) in FIELDS.items()}
    with written_atomically(path) as f:
        f.attrs["schema"] = SCHEMA
        f.attrs["schema_version"] = SCHEMA_VERSION
        for key in ATTRIBUTES:
            f.attrs[key] = shard.attrs[key]
        f.attrs["checksum"] = shard_checksum(shard.attrs, arrays)
        for name, data in arrays.items():
            if FIELDS[name][1] == "str":
                f.create_dataset(name, data=data, dtype=h5py.string_dtype())
            else:
                f.create_dataset(name, data=data, **({"compression": "gzip", "shuffle": True} if data.ndim > 1 else {}))


def read_shard(path: Path) -> Shard:
    """Reads and checks a shard (version 2 or 3, see the module doc); a file that is not a
    whole, unaltered shard of this schema (checksum, shapes, success agreeing with reason) is
    a ValueError naming it."""
    path = Path(path)
    try:
        with h5py.File(path, "r") as f:
            attrs = {key: _plain(value) for key, value in f.attrs.items()}
            version = attrs.get("schema_version")
            if attrs.get("schema") != SCHEMA or version not in READABLE_VERSIONS:
                raise ValueError(f"shard '{path}': not a {SCHEMA} v{SCHEMA_VERSION} file "
                                 f"(schema {attrs.get('schema')!r} v{version!r}); rebuild it with this code")
            names = V2_FIELDS if version == 2 else tuple(FIELDS)
            missing = [name for name in names if name not in f]
            if missing:
                raise ValueError(f"shard '{path}': corrupt, missing datasets {missing}")
            arrays = {name: f[name].asstr()[()] if FIELDS[name][1] == "str" else f[name][()] for name in names}
    except OSError as error:
        raise ValueError(f"shard '{path}': corrupt or not an HDF5 file ({error})") from None
    missing = [key for key in ATTRIBUTES if key not in attrs]
    if missing:
        raise ValueError(f"shard '{path}': corrupt, missing attributes {missing}")
    if attrs.get("checksum") != shard_checksum(attrs, arrays, names):
        raise ValueError(f"shard '{path}': corrupt, its contents do not match its checksum")
    if version == 2:
        n = len(arrays["q"])
        arrays["joint_angles"] = np.full((n, NUM_JOINTS), np.nan, np.float32)
        arrays["perturbation"] = np.full(n, NO_PERTURBATION, dtype=object)
    _check_fields(arrays, f"shard '{path}'")
    return Shard(attrs, arrays)


def read_shard_fields(path: Path, names, rows: np.ndarray) -> dict[str, np.ndarray]:
    """The fields ``names`` at the increasing row indices ``rows`` of a shard that `read_shard`
    has checked (nothing is verified here; a version 2 shard's missing fields read as their
    defaults)."""
    with h5py.File(path, "r") as f:
        n = len(rows)
        out = {}
        for name in names:
            if name in f:
                data = f[name]
                out[name] = (data.asstr() if FIELDS[name][1] == "str" else data)[np.asarray(rows)]
            elif name == "joint_angles":
                out[name] = np.full((n, NUM_JOINTS), np.nan, np.float32)
            elif name == "perturbation":
                out[name] = np.full(n, NO_PERTURBATION, dtype=object)
            else:
                raise ValueError(f"shard '{path}': no field '{name}'")
    return out


def shard_checksum(attrs: dict, arrays: dict[str, np.ndarray], names: tuple[str, ...] = tuple(FIELDS)) -> str:
    """The sha256 (hex) of a shard's ``ATTRIBUTES`` and its fields ``names`` (all of ``FIELDS``;
    a version 2 shard: ``V2_FIELDS``), see the module docstring."""
    digest = hashlib.sha256(json.dumps({key: _plain(attrs[key]) for key in ATTRIBUTES}, sort_keys=True).encode())
    for name in names:
        data, dtype = arrays[name], FIELDS[name][1]
        digest.update(repr(np.shape(data)).encode())
        if dtype == "str":
            for text in data:
                encoded = str(text).encode()
                digest.update(len(encoded).to_bytes(8, "little") + encoded)
        else:
            digest.update(np.ascontiguousarray(data, dtype=dtype).tobytes())
    return digest.hexdigest()


def _plain(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value.item() if isinstance(value, np.generic) else value


def _check_fields(arrays: dict, what: str) -> None:
    missing = [name for name in FIELDS if name not in arrays]
    if missing:
        raise ValueError(f"{what}: missing fields {missing}")
    n = len(arrays["q"])
    taxels = np.shape(arrays["pressure"])[1] if np.ndim(arrays["pressure"]) == 2 else None
    for name, (trailing, _) in FIELDS.items():
        expected = (n,) + tuple(taxels if d == "T" else d for d in trailing)
        if np.shape(arrays[name]) != expected:
            raise ValueError(f"{what}: field '{name}' has shape {np.shape(arrays[name])}, expected {expected}")
    success, reason = np.asarray(arrays["success"], bool), np.asarray(arrays["reason"], dtype=object)
    disagree = np.flatnonzero(success != (reason == "success"))
    if len(disagree):
        row = int(disagree[0])
        raise ValueError(f"{what}: row {row}: success={bool(success[row])} contradicts reason '{reason[row]}' "
                         f"({len(disagree)} such rows)")

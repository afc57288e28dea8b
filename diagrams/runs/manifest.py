"""The settings file that claims an output directory for one run (keeping eval runs and
dataset builds (and view caches) in directories of their own, one writer at a time), and the run-wide checks of
a run's method (built, its weights loaded and digested), split and station config."""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Callable
from pathlib import Path

from diagrams.methods.interface import GraspMethod
from diagrams.methods.registry import method_class, method_names
from diagrams.runs.jsonl import write_json
from diagrams.runs.run_lock import directory_lock
from diagrams.station.config import (
    LcmHandDriver,
    resolve_station_yaml,
    station_config_from_yaml,
    station_config_yaml,
)
from learned.pretrained import SHIPPED_WEIGHTS, WEIGHTS_FILE
from learned.tensor_files import file_sha256


def check_method_and_split(method: str, split: str, flag: str, splits: tuple[str, ...] = ("seen", "unseen")) -> None:
    """ValueError unless ``method`` is a registered method (given as ``flag``) and ``split``
    is one of ``splits``."""
    if method not in method_names():
        raise ValueError(f"{flag} '{method}': unknown (known: {', '.join(method_names())})")
    if split not in splits:
        raise ValueError(f"--split '{split}': must be {' or '.join(repr(s) for s in splits)}")


# The manifest of each kind of run, and the other files only that kind writes; ``errors.jsonl``
# (both kinds) counts as a run's file too, so it is never picked up without its manifest.
RUN_FILES = {
    "run.json": ("an eval run", ("grasps.jsonl", "summary.json", "tactile", "errors.jsonl")),
    "build.json": ("a dataset build", ("shards", "errors.jsonl")),
    "views.json": ("a view cache", ("views", "errors.jsonl")),
}


def directory_kind(directory: Path) -> str | None:
    """What ``directory`` holds by its manifest: 'an eval run', 'a dataset build', 'a view cache', or None."""
    for name, (kind, _) in RUN_FILES.items():
        if (Path(directory) / name).exists():
            return kind
    return None


def load_method(name: str, flag: str) -> tuple[Callable[[], GraspMethod], dict[str, str]]:
    """The class of the method ``name`` (given as ``flag``), after building it and loading its
    weights here (`GraspMethod.load_weights`), and the sha256 of each weights file it loads,
    by directory (relative to the shipped weights when it is one of them), which the run
    records so that a resume with other weights is refused. A method that cannot be built or
    whose weights cannot be loaded is a ValueError naming it and the file, before a run starts."""
    factory = method_class(name)
    instance = factory()  # a method that cannot even be built fails the run here, not per object
    try:
        directories = instance.load_weights() if hasattr(instance, "load_weights") else ()
    except (OSError, ValueError, RuntimeError) as error:
        raise ValueError(f"{flag} '{name}': its weights cannot be loaded: {error}") from None
    return factory, {_weights_name(Path(d)): file_sha256(Path(d) / WEIGHTS_FILE) for d in directories}


def _weights_name(directory: Path) -> str:
    with contextlib.suppress(ValueError):
        return str(directory.resolve().relative_to(SHIPPED_WEIGHTS.resolve()))
    return str(directory.resolve())


@contextlib.contextmanager
def claim_manifest(manifest: Path, wanted: dict, what: str):
    """Claims ``manifest.parent`` for one run for the block: creates it, takes its lock (one
    writer at a time: `directory_lock`), and writes ``wanted`` (the run's settings) to
    ``manifest`` (``run.json`` for an eval, ``build.json`` for a dataset build), or checks that
    the one there is the same. Refused with a ValueError, before anything is written: a path
    that is a file, below a file, or not writable; a directory of the other kind of run (its
    manifest or its files); this kind's files without a manifest; another run's manifest
    (``what`` names it; the message names the differing settings); a directory another
    process is writing to (named by its pid)."""
    _check_claim(manifest, wanted, what)
    manifest.parent.mkdir(parents=True, exist_ok=True)
    with directory_lock(manifest.parent):
        if not _check_claim(manifest, wanted, what):  # checked again under the lock: nobody claimed it meanwhile
            write_json(manifest, wanted)
        yield


def check_output_directory(out: Path) -> None:
    """ValueError unless ``out`` is a directory this process may write to, or one it may create."""
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out '{out}': is a file, not a directory")
    existing = out
    while not existing.exists():
        if existing.is_symlink():
            raise ValueError(f"--out '{out}': '{existing}' is a broken symbolic link")
        existing = existing.parent
    if not existing.is_dir():
        raise ValueError(f"--out '{out}': '{existing}' is a file, not a directory")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise ValueError(f"--out '{out}': '{existing}' is not writable by this user")


def _check_claim(manifest: Path, wanted: dict, what: str) -> bool:
    """The checks of `claim_manifest` (ValueError); whether ``manifest`` is there already."""
    out = manifest.parent
    if manifest.name not in RUN_FILES:
        raise ValueError(f"manifest '{manifest}': not one of {sorted(RUN_FILES)}")
    check_output_directory(out)
    kind, own_files = RUN_FILES[manifest.name]
    for other, (other_kind, other_files) in RUN_FILES.items():
        found = [n for n in (other, *other_files) if n not in own_files and (out / n).exists()]
        if other != manifest.name and found:
            raise ValueError(f"output directory '{out}' holds {other_kind} ({', '.join(found)}), not "
                             f"{kind}; choose another --out")
    if not manifest.exists():
        strays = [n for n in own_files if (out / n).exists()]
        if strays:
            raise ValueError(f"output directory '{out}' holds {', '.join(strays)} but no {manifest.name}; "
                             f"refusing to add to it")
        return False
    try:
        found = json.loads(manifest.read_text())
    except ValueError as error:
        raise ValueError(f"manifest '{manifest}': not valid JSON ({error})") from None
    if not isinstance(found, dict):
        raise ValueError(f"manifest '{manifest}': a JSON {type(found).__name__}, not an object")
    if found != wanted:
        raise ValueError(f"output directory '{out}' holds {what} (differs in: "
                         f"{'; '.join(_differences(found, wanted, manifest.name))}); choose another --out")
    return True


def _differences(found: dict, wanted: dict, name: str) -> list[str]:
    """Each key whose value differs between a manifest and this run, named with how: a key of
    the file only, of this run only, or, for a mapping (the weights' digests), its keys that differ."""
    missing = object()
    rows = []
    for key in sorted(set(found) | set(wanted)):
        there, here = found.get(key, missing), wanted.get(key, missing)
        if there == here:
            continue
        if here is missing:
            rows.append(f"{key} (in {name}, not a setting of this run)")
        elif there is missing:
            rows.append(f"{key} (a setting of this run, missing in {name})")
        elif isinstance(there, dict) and isinstance(here, dict):
            inner = sorted(k for k in set(there) | set(here) if there.get(k) != here.get(k))
            rows.append(f"{key}: " + ", ".join(
                f"{k} ({_short(there.get(k))} in {name}, {_short(here.get(k))} now)" for k in inner))
        else:
            rows.append(key)
    return rows


def _short(value) -> str:
    """A value as a difference shows it: a digest's first 12 characters, None as 'none'."""
    if value is None:
        return "none"
    text = str(value)
    return text[:12] if len(text) == 64 else text


def resolve_station_config(settings) -> None:
    """Replaces a frozen settings object's ``station_config`` (YAML text; None: protocol v1) by
    the checked, fully written-out text that the run records and its workers load, so a run
    records the configuration's contents, never a path that may change under it. Runs simulate
    the hand: a config whose hand is driven over LCM (a real hand) is refused here."""
    text = settings.station_config if settings.station_config is not None else resolve_station_yaml()
    config = station_config_from_yaml(text, "--config")
    if isinstance(config.hand_driver, LcmHandDriver):
        raise ValueError("--config: hand_driver is an !LcmHandDriver (a hand over LCM); runs execute grasps "
                         "on the simulated hand: use hand_driver: !SimHandDriver {}")
    object.__setattr__(settings, "station_config", station_config_yaml(config))

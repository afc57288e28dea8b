"""The settings file that claims an output directory for one run (keeping eval runs and
dataset builds in directories of their own), and the checks of a run's method and split names."""

from __future__ import annotations

import json
from pathlib import Path

from diagrams.methods.registry import method_names
from diagrams.runs.jsonl import write_json
from diagrams.station.config import resolve_station_yaml, station_config_from_yaml, station_config_yaml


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
}


def directory_kind(directory: Path) -> str | None:
    """What ``directory`` holds by its manifest: 'an eval run', 'a dataset build', or None."""
    for name, (kind, _) in RUN_FILES.items():
        if (Path(directory) / name).exists():
            return kind
    return None


def claim_manifest(manifest: Path, wanted: dict, what: str) -> None:
    """Claims ``manifest.parent`` for one run: creates it and writes ``wanted`` (the run's
    settings) to ``manifest`` (``run.json`` for an eval, ``build.json`` for a dataset build),
    or checks that the one there is the same. Refused with a ValueError, before anything is
    written: a path that is a file; a directory of the other kind of run (its manifest or
    its files); this kind's files without a manifest; another run's manifest (``what``
    names it; the message names the differing settings)."""
    out = manifest.parent
    if manifest.name not in RUN_FILES:
        raise ValueError(f"manifest '{manifest}': not one of {sorted(RUN_FILES)}")
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out '{out}': is a file, not a directory")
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
        out.mkdir(parents=True, exist_ok=True)
        write_json(manifest, wanted)
        return
    try:
        found = json.loads(manifest.read_text())
    except ValueError as error:
        raise ValueError(f"manifest '{manifest}': not valid JSON ({error})") from None
    if found != wanted:
        differing = sorted(k for k in wanted if found.get(k) != wanted[k])
        raise ValueError(f"output directory '{out}' holds {what} (differs in: "
                         f"{', '.join(differing)}); choose another --out")


def resolve_station_config(settings) -> None:
    """Replaces a frozen settings object's ``station_config`` (YAML text; None: protocol v1) by
    the checked, fully written-out text that the run records and its workers load, so a run
    records the configuration's contents, never a path that may change under it."""
    text = settings.station_config if settings.station_config is not None else resolve_station_yaml()
    object.__setattr__(settings, "station_config", station_config_yaml(station_config_from_yaml(text, "--config")))

"""The settings file that claims an output directory for one run, and the checks of a run's
method and split names."""

from __future__ import annotations

import json
from pathlib import Path

from diagrams.methods.registry import method_names
from diagrams.station.config import resolve_station_yaml, station_config_from_yaml, station_config_yaml


def check_method_and_split(method: str, split: str, flag: str) -> None:
    """ValueError unless ``method`` is a registered method (given as ``flag``) and ``split``
    is 'seen' or 'unseen'."""
    if method not in method_names():
        raise ValueError(f"{flag} '{method}': unknown (known: {', '.join(method_names())})")
    if split not in ("seen", "unseen"):
        raise ValueError(f"--split '{split}': must be 'seen' or 'unseen'")


def claim_manifest(manifest: Path, wanted: dict, what: str) -> None:
    """Writes ``wanted`` to ``manifest`` (a JSON file of a run's settings), or checks that the
    one there is the same; another run's is a ValueError naming the differing settings, and
    nothing in the directory is touched."""
    if not manifest.exists():
        manifest.write_text(json.dumps(wanted, indent=2))
        return
    found = json.loads(manifest.read_text())
    if found != wanted:
        differing = sorted(k for k in wanted if found.get(k) != wanted[k])
        raise ValueError(f"output directory '{manifest.parent}' holds {what} (differs in: "
                         f"{', '.join(differing)}); choose another --out")


def resolve_station_config(settings) -> None:
    """Replaces a frozen settings object's ``station_config`` (YAML text; None: protocol v1) by
    the checked, fully written-out text that the run records and its workers load, so a run
    records the configuration's contents, never a path that may change under it."""
    text = settings.station_config if settings.station_config is not None else resolve_station_yaml()
    object.__setattr__(settings, "station_config", station_config_yaml(station_config_from_yaml(text, "--config")))

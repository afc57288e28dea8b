"""Append-only JSONL logs that survive a crash: fsynced appends, torn last lines dropped."""

from __future__ import annotations

import json
import os
from pathlib import Path


def read_jsonl(path: Path) -> list[dict]:
    """Records of a JSONL file; a torn last line (a crash mid-write) is dropped from the file."""
    if not path.exists():
        return []
    lines = path.read_text().splitlines(keepends=True)
    records, good = [], 0
    for line in lines:
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            break
        good += len(line)
    if good < path.stat().st_size:
        with open(path, "r+") as f:
            f.truncate(good)
    return records


def append_jsonl(path: Path, records: list[dict]) -> None:
    with open(path, "a") as f:
        for record in records:
            f.write(json.dumps(record) + "\n")
        f.flush()
        os.fsync(f.fileno())

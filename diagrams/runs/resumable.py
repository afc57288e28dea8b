"""The loop of a resumable per-object benchmark: one writer per output folder, the objects not
yet recorded run (in parallel), each one's records appended once it is done, a bad object
recorded with its reason while the others go on."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

from diagrams.runs.jsonl import append_jsonl, read_jsonl
from diagrams.runs.parallel import run_tasks
from diagrams.runs.run_lock import directory_lock


def resume_object_records(work: Callable[[tuple], tuple[str, list[dict], str | None]], ids: list[str],
                          payload: tuple, out: Path, settings: dict, workers: int, say=print) -> list[dict]:
    """Runs ``work((object_id, *payload))`` -> (object_id, records, error) for each of ``ids``
    not yet in ``out/grasps.jsonl`` or ``out/errors.jsonl``, appending the records (or the
    error, said with ``say``) as each object finishes; returns the records of ``ids``.
    ``settings`` (JSON) are what make the records comparable: kept in ``out/settings.json``, and
    another run's are refused (SystemExit naming the file). A second call on the same ``out``
    while one runs is a ValueError (`directory_lock`)."""
    out.mkdir(parents=True, exist_ok=True)
    records_path, errors_path, manifest = out / "grasps.jsonl", out / "errors.jsonl", out / "settings.json"
    with directory_lock(out):
        if manifest.exists() and json.loads(manifest.read_text()) != settings:
            raise SystemExit(f"{manifest}: another run's settings ({manifest.read_text().strip()}); use another --out")
        manifest.write_text(json.dumps(settings))
        done = {r["object_id"] for r in read_jsonl(records_path)} | {e["object_id"] for e in read_jsonl(errors_path)}
        for object_id, records, error in run_tasks(work, [(i, *payload) for i in ids if i not in done], workers):
            if error is not None:
                append_jsonl(errors_path, [{"object_id": object_id, "reason": error}])
                say(f"object '{object_id}' skipped: {error}")
                continue
            append_jsonl(records_path, records)
    wanted = set(ids)
    return [r for r in read_jsonl(records_path) if r["object_id"] in wanted]

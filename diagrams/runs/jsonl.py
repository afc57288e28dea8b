"""The run records palmgrasp writes, in strict JSON (no NaN or Infinity: a value that cannot
be computed is null, with a reason beside it):

- `write_json`: a whole file, written atomically (a temporary file, fsynced, then renamed).
- `append_jsonl` / `read_jsonl`: append-only JSONL logs that survive a crash. An append is
  fsynced and always starts on a new line; the only line a reader drops is a torn last one
  (no trailing newline and not valid JSON: a crash mid-write), which the next append removes.
  Any other bad line is a ValueError naming the file and the line.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path


def write_json(path: Path, obj) -> None:
    """Writes ``obj`` to ``path`` as indented strict JSON, atomically: a crash leaves either the
    old file or the whole new one."""
    path = Path(path)
    text = _dumps(obj, path, indent=2) + "\n"
    temporary = path.with_name(f".{path.name}.tmp")
    with open(temporary, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(temporary, path)


def read_jsonl(path: Path) -> list[dict]:
    """The records (JSON objects, one a line) of ``path``; none when it does not exist."""
    path = Path(path)
    if not path.exists():
        return []
    lines = path.read_bytes().split(b"\n")
    torn = lines.pop()  # after the last newline: empty, or a last line without its newline
    records = [_record(line, path, number) for number, line in enumerate(lines, 1)]
    if torn:
        try:
            records.append(_record(torn, path, len(lines) + 1))
        except ValueError:
            pass  # a crash mid-write: dropped, and removed by the next append
    return records


def append_jsonl(path: Path, records: list[dict]) -> None:
    """Appends ``records`` to ``path`` as strict JSON lines, fsynced; a torn last line already
    there is removed first, and a whole last line without its newline gets one."""
    path = Path(path)
    text = "".join(_dumps(record, path) + "\n" for record in records)
    with open(path, "a+b") as f:
        start = _last_line_start(f)
        f.seek(start)
        last = f.read()
        if last:
            try:
                _record(last, path, None)
                f.write(b"\n")
            except ValueError:
                f.truncate(start)
        f.write(text.encode())
        f.flush()
        os.fsync(f.fileno())


def _record(line: bytes, path: Path, number: int | None) -> dict:
    where = f"'{path}' line {number}" if number is not None else f"'{path}' last line"
    try:
        record = json.loads(line, parse_constant=_refuse_constant)
    except ValueError as error:
        raise ValueError(f"{where}: not valid JSON ({error})") from None
    if not isinstance(record, dict):
        raise ValueError(f"{where}: a {type(record).__name__}, not a JSON object")  # noqa: TRY004 (bad file content)
    return record


def _refuse_constant(name: str):
    raise ValueError(f"{name} is not JSON")


def _dumps(obj, path: Path, indent: int | None = None) -> str:
    try:
        return json.dumps(obj, allow_nan=False, indent=indent)
    except ValueError:
        key = _non_finite(obj)
        raise ValueError(f"'{path}': {key or 'a value'} is not a finite number; write null with a reason "
                         f"instead") from None


def _non_finite(obj, key: str = "") -> str | None:
    """The key path of the first NaN or infinite float in ``obj`` (None when there is none)."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return key or "the value"
    items = obj.items() if isinstance(obj, dict) else enumerate(obj) if isinstance(obj, (list, tuple)) else ()
    for k, value in items:
        found = _non_finite(value, f"{key}.{k}" if key else str(k))
        if found:
            return found
    return None


def _last_line_start(f) -> int:
    """The offset just after the last newline of the open binary file ``f`` (0 if none)."""
    end = f.seek(0, os.SEEK_END)
    position = end
    while position > 0:
        step = min(65536, position)
        f.seek(position - step)
        newline = f.read(step).rfind(b"\n")
        if newline >= 0:
            return position - step + newline + 1
        position -= step
    return 0

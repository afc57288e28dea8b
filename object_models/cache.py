"""The asset cache: one verified folder of products per object and processing version.

Layout: `$PALMGRASP_CACHE` (default `~/.cache/palmgrasp`) / `objects/v<PROCESSING_VERSION>/
<source>/<name>/` holding the products and `manifest.json` (processing version, object id,
source hash, sha256 of every product file). An entry that fails any check is rebuilt.
Entries are built in a temporary folder beside their final place and renamed into it,
so crashed or concurrent builders never leave a partial entry.
"""

import hashlib
import json
import logging
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

from object_models.processing import PROCESSING_VERSION

MANIFEST_FILE = "manifest.json"
log = logging.getLogger(__name__)


def default_cache_root() -> Path:
    """`$PALMGRASP_CACHE` if set, else `~/.cache/palmgrasp`."""
    return Path(os.environ.get("PALMGRASP_CACHE") or Path.home() / ".cache" / "palmgrasp")


def file_sha256(path: Path) -> str:
    with open(path, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()


class AssetCache:
    """Verified, atomically written object entries under one root folder."""

    def __init__(self, root: Path):
        self.root = Path(root)

    def entry_dir(self, object_id: str) -> Path:
        source, name = object_id.split("/", 1)
        return self.root / "objects" / f"v{PROCESSING_VERSION}" / source / name

    def problem(self, object_id: str, source_hash: str) -> str | None:
        """Why the entry of `object_id` is unusable (missing, stale or corrupt), or None."""
        entry = self.entry_dir(object_id)
        try:
            manifest = json.loads((entry / MANIFEST_FILE).read_text())
            if manifest["processing_version"] != PROCESSING_VERSION:
                return f"stale: processing version {manifest['processing_version']}"
            if manifest["object_id"] != object_id or manifest["source_hash"] != source_hash:
                return "stale: source inputs changed"
            for name, digest in manifest["files"].items():
                if file_sha256(entry / name) != digest:
                    return f"corrupt: {name} does not match its sha256"
        except FileNotFoundError as e:
            return f"missing: {Path(e.filename).name}"
        except (OSError, ValueError, KeyError, TypeError) as e:
            return f"corrupt: unreadable manifest or file ({e})"
        return None

    def get_or_build(
        self, object_id: str, source_hash: str, build: Callable[[Path], None]
    ) -> Path:
        """The verified entry of `object_id`, built by `build(folder)` if unusable."""
        problem = self.problem(object_id, source_hash)
        if problem is None:
            return self.entry_dir(object_id)
        log.info("object '%s': building cache entry (%s)", object_id, problem)
        entry = self.entry_dir(object_id)
        entry.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{entry.name}.build-", dir=entry.parent))
        try:
            build(tmp)
            files = sorted(p for p in tmp.rglob("*") if p.is_file())
            manifest = {
                "processing_version": PROCESSING_VERSION,
                "object_id": object_id,
                "source_hash": source_hash,
                "files": {p.relative_to(tmp).as_posix(): file_sha256(p) for p in files},
            }
            (tmp / MANIFEST_FILE).write_text(json.dumps(manifest, indent=1))
            self._install(tmp, entry, object_id, source_hash)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        return entry

    def _install(self, tmp: Path, entry: Path, object_id: str, source_hash: str) -> None:
        """Rename `tmp` to `entry`, first moving aside an unusable entry already there."""
        try:
            os.rename(tmp, entry)
            return
        except OSError:
            pass  # an entry exists: one another worker just built, or an unusable one
        if self.problem(object_id, source_hash) is None:
            return
        trash = Path(tempfile.mkdtemp(prefix=f".{entry.name}.old-", dir=entry.parent))
        try:
            os.rename(entry, trash / "entry")
        except FileNotFoundError:
            pass
        try:
            os.rename(tmp, entry)
        except OSError:
            if self.problem(object_id, source_hash) is not None:
                raise
        finally:
            shutil.rmtree(trash, ignore_errors=True)

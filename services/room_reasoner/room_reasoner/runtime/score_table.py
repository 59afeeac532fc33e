"""A persistent table of per-object label scores: (object, label) -> one float.

The object_nb mode (domain.equations.object_nb_score) needs, for every object o and label r,
the continuation log-likelihood of one prompt of o alone ("A {o} is usually found in the
{r}."). Those do not depend on the rest of a frontier, so each is computed once per model and
kept: in memory, and (when the scorer has a stable identity) in one JSON file under
`<cache_dir>/score_tables/<key>.json`, the key a hash of (backend, model, revision, template,
the row path: the whole continuation or only its first token, TABLE_VERSION). A new
(object, label) pair is scored on demand by the caller and added; the file is rewritten
atomically (temporary file + rename) after each addition, so a crash never leaves a
half-written table and a restarted service does not score known objects again.
A file that is unreadable or belongs to another key is ignored (logged) and rebuilt.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import tempfile
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)

# Bumped when the meaning of a stored number changes (old files are then ignored).
TABLE_VERSION = 1
# Permissions of a table file (readable by other users of a shared cache, like the models).
TABLE_FILE_MODE = 0o644
# Characters of the hex key in the file name.
KEY_CHARS = 16


def table_key(identity: Sequence[str]) -> str:
    """Hex key of a table: sha256 over the identity parts (backend, model, revision,
    template, row path; see runtime.object_nb.table_identity) and the version."""
    text = "\x1f".join([*identity, f"v{TABLE_VERSION}"])
    return hashlib.sha256(text.encode()).hexdigest()[:KEY_CHARS]


class ScoreTable:
    """(object, label) -> score, thread-safe; persisted to `path` when it is given."""

    def __init__(self, identity: Sequence[str], path: Path | None = None) -> None:
        self.identity = list(identity)
        self.key = table_key(identity)
        self.path = path
        self._data: dict[str, dict[str, float]] = {}
        self._lock = threading.Lock()
        if path is not None and path.is_file():
            self._data = self._read(path)

    @classmethod
    def in_dir(cls, identity: Sequence[str], folder: Path | None) -> ScoreTable:
        """The table of `identity`, stored in `folder` (None: memory only)."""
        if folder is None:
            return cls(identity)
        return cls(identity, folder / f"{table_key(identity)}.json")

    def _read(self, path: Path) -> dict[str, dict[str, float]]:
        try:
            raw: Any = json.loads(path.read_text())
            if raw.get("key") != self.key or raw.get("version") != TABLE_VERSION:
                log.warning("score table %s belongs to another model or version; rebuilt", path)
                return {}
            scores = raw["scores"]
            out = {
                str(obj): {str(lab): float(v) for lab, v in row.items()}
                for obj, row in scores.items()
            }
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
            log.warning("score table %s unreadable (%s); rebuilt", path, exc)
            return {}
        if any(not math.isfinite(v) for row in out.values() for v in row.values()):
            log.warning("score table %s holds a non-finite score; rebuilt", path)
            return {}
        log.info("score table %s: %d objects", path, len(out))
        return out

    def __len__(self) -> int:
        with self._lock:
            return len(self._data)

    def forget(self) -> None:
        """Empty the table in memory (a benchmark's cold start); its file is left as it is."""
        with self._lock:
            self._data.clear()

    def get(self, obj: str, label: str) -> float | None:
        with self._lock:
            row = self._data.get(obj)
            return None if row is None else row.get(label)

    def missing(self, objects: Sequence[str], labels: Sequence[str]) -> list[tuple[str, str]]:
        """The (object, label) pairs not in the table, in order, without repeats."""
        with self._lock:
            pairs = dict.fromkeys(
                (o, lab) for o in objects for lab in labels if lab not in self._data.get(o, {})
            )
        return list(pairs)

    def rows(self, objects: Sequence[str], labels: Sequence[str]) -> list[list[float]]:
        """One row per object, one score per label (KeyError for a pair not in the table)."""
        with self._lock:
            return [[self._data[o][lab] for lab in labels] for o in objects]

    def add(self, scores: dict[tuple[str, str], float]) -> None:
        """Add scored pairs and persist the table (when it has a path)."""
        if not scores:
            return
        with self._lock:
            for (obj, label), value in scores.items():
                self._data.setdefault(obj, {})[label] = float(value)
            if self.path is not None:
                self._write(self.path)

    def _write(self, path: Path) -> None:
        body = {
            "version": TABLE_VERSION,
            "key": self.key,
            "identity": self.identity,
            "scores": self._data,
        }
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".tmp")
            with os.fdopen(fd, "w") as fh:
                json.dump(body, fh)
            os.chmod(tmp, TABLE_FILE_MODE)  # mkstemp makes it owner-only
            os.replace(tmp, path)
        except OSError as exc:  # a read-only cache dir: keep serving from memory
            log.warning("cannot write score table %s (%s); kept in memory only", path, exc)

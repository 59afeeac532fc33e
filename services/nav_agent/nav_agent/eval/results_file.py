"""Crash-safe ``episodes.jsonl``: one JSON object per finished episode.

Each record is written as one ``write`` of a full line followed by flush and fsync, so a
SIGKILL can at worst leave a truncated last line; the reader drops such a line (and reports
it), and resume re-runs that episode.
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path

from nav_agent.eval.records import EpisodeRecord

log = logging.getLogger(__name__)


def read_records(path: Path) -> list[EpisodeRecord]:
    """All complete records; a torn last line is ignored, a bad line elsewhere is an error."""
    if not path.exists():
        return []
    lines = path.read_bytes().split(b"\n")
    records: list[EpisodeRecord] = []
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        is_last = number == len(lines) or all(not rest.strip() for rest in lines[number:])
        try:
            records.append(EpisodeRecord.from_json(json.loads(line)))
        except (json.JSONDecodeError, UnicodeDecodeError, TypeError, ValueError) as exc:
            if is_last:
                log.warning("%s:%d: dropping a torn last line (%s)", path, number, exc)
                continue
            raise ValueError(f"{path}:{number}: not a valid episode record: {exc}") from exc
    return records


def repair(path: Path) -> None:
    """Rewrite the file without a torn last line, so later appends start on a fresh line."""
    if not path.exists():
        return
    data = path.read_bytes()
    if not data or data.endswith(b"\n"):
        return
    keep = data[: data.rfind(b"\n") + 1] if b"\n" in data else b""
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_bytes(keep)
    os.replace(tmp, path)


class ResultsWriter:
    """Appends records to ``episodes.jsonl``; opened once per run."""

    def __init__(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        repair(path)
        self.path = path
        self._fh = path.open("ab")

    def append(self, record: EpisodeRecord) -> None:
        line = json.dumps(record.to_json(), sort_keys=True).encode() + b"\n"
        self._fh.write(line)
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        self._fh.close()

    def __enter__(self) -> ResultsWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

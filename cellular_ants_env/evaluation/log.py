"""The per-episode log: JSON lines, appended so that a kill at any moment loses at most the
episode in flight, and read back so that a rerun resumes without duplicating records.

Each record is written with one ``write`` of a whole line, flushed and synced. A torn last line
(a kill during that write) is cut off when the log is opened again.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

#: The fields that identify an episode across reruns.
KEY_FIELDS = ("protocol", "policy", "checkpoint", "suite", "scenario", "seed", "backend")


def record_key(record: dict[str, Any]) -> tuple[Any, ...]:
    return tuple(record.get(field) for field in KEY_FIELDS)


class EpisodeLog:
    """Append-only JSON-lines file of episode records."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.records: list[dict[str, Any]] = self._load()
        self._keys = {record_key(r) for r in self.records}

    def _load(self) -> list[dict[str, Any]]:
        if not self.path.exists():
            return []
        data = self.path.read_bytes()
        end = data.rfind(b"\n") + 1  # everything after the last newline is a torn write
        if end < len(data):
            with open(self.path, "r+b") as handle:
                handle.truncate(end)
                handle.flush()
                os.fsync(handle.fileno())
        records = []
        for number, line in enumerate(data[:end].splitlines(), start=1):
            if not line.strip():
                continue
            try:
                records.append(json.loads(line))
            except json.JSONDecodeError as err:
                raise ValueError(f"{self.path}: line {number} is not a JSON record ({err}); fix or remove it") from None
        return records

    def __contains__(self, key: tuple[Any, ...]) -> bool:
        return key in self._keys

    def append(self, record: dict[str, Any]) -> None:
        """Append one record (a duplicate of a logged episode is skipped)."""
        key = record_key(record)
        if key in self._keys:
            return
        line = (json.dumps(record, sort_keys=True) + "\n").encode()
        with open(self.path, "ab") as handle:
            handle.write(line)
            handle.flush()
            os.fsync(handle.fileno())
        self.records.append(record)
        self._keys.add(key)

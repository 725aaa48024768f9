"""The per-episode log: JSON lines, appended so that a kill at any moment loses at most the
episode in flight, read back so that a rerun resumes without duplicating records.

Guarantees:

* **One writer at a time.** An ``EpisodeLog`` holds an exclusive lock (``fcntl.flock``) on the
  file from opening to ``close()`` (or the end of the process); a second writer waits up to
  ``lock_timeout`` seconds, then gets a ``LogError`` saying another process writes the log.
* **Nothing lost.** Each record is one ``write`` of a whole line, flushed and synced. When the
  log is opened, a last record that is complete but lacks its newline (a kill between the two)
  gets the newline; an unparsable last fragment (a kill during the write) is moved to
  ``<log>.corrupt``, never dropped. ``set_aside`` counts those lines.
* **Nothing counted twice.** Records are read back de-duplicated by their key (``KEY_FIELDS``;
  the first one wins), ``duplicates`` counts the others, and a record already logged is not
  appended again.
* **Bad input is refused before any episode runs**: a path that is no regular file, a folder
  that cannot be written, a line that is no record (not JSON, not an object, no metrics, a
  string where a number belongs) is a ``LogError`` naming the file and the line.
* **Packed beside, unpacked on use.** A log may be kept as ``<log>.xz`` (the committed results
  are: 53 MB of JSON lines pack into 1.9 MB). Opening a log whose file is missing but whose
  ``.xz`` is there unpacks it first (atomically, at most ``MAX_UNPACKED_BYTES``, and only if it
  has the SHA-256 recorded in ``<log>.sha256``, when there is one); ``pack`` writes the ``.xz``
  from the log (atomically) and records the log's hash, and the leaderboard repacks a log whose
  packed copy is older than it (``stale``), so the two never disagree for long.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import lzma
import math
import os
import time
from numbers import Real
from pathlib import Path
from typing import IO, Any

from cellular_ants_env.files import atomic_path, write_text

#: The fields that identify an episode across reruns (``revision``: a scripted policy's, see
#: ``evaluation.registry.REVISIONS``; absent, as in older records, it reads as ``None``).
KEY_FIELDS = ("protocol", "policy", "checkpoint", "suite", "scenario", "seed", "backend", "revision")
#: Seconds a writer waits for another process's lock by default.
LOCK_TIMEOUT = 10.0


class LogError(ValueError):
    """An episode log that cannot be read or written as it is (the message names the file)."""


#: The largest log ``unpack`` writes (a packed file that inflates beyond it is refused).
MAX_UNPACKED_BYTES = 4 * 2**30


def packed(path: str | Path) -> Path:
    """Where the packed copy of log ``path`` is kept: ``<log>.xz``."""
    path = Path(path)
    return path.with_name(path.name + ".xz")


def recorded_hash(path: str | Path) -> Path:
    """Where the SHA-256 of log ``path`` is recorded when it is packed: ``<log>.sha256``, in
    ``sha256sum``'s format (``sha256sum -c`` checks the unpacked log)."""
    path = Path(path)
    return path.with_name(path.name + ".sha256")


def record_hash(path: str | Path, digest: str) -> Path:
    """Write ``digest`` (the SHA-256 of file ``path``, hex) to ``recorded_hash(path)`` as
    ``sha256sum`` writes it; returns that file."""
    path = Path(path)
    return write_text(recorded_hash(path), f"{digest}  {path.name}\n")


def _recorded(path: Path) -> str | None:
    """The digest recorded for log ``path``, if there is a record."""
    record = recorded_hash(path)
    if not record.is_file():
        return None
    fields = record.read_text().split()
    if len(fields) != 2 or len(fields[0]) != 64 or fields[1] != path.name:
        raise LogError(f"{str(record)!r}: not a sha256sum line for {path.name}")
    return fields[0]


def unpack(path: str | Path, limit: int = MAX_UNPACKED_BYTES) -> bool:
    """Write log ``path`` from its packed copy when the log is missing and the copy is there
    (True then); the log appears whole or not at all, and only if it has the SHA-256 recorded
    beside it (``recorded_hash``) when one is."""
    path = Path(path)
    source = packed(path)
    if path.exists() or not source.is_file():
        return False
    expected = _recorded(path)
    written = 0
    digest = hashlib.sha256()
    try:
        with lzma.open(source, "rb") as inp, atomic_path(path) as tmp, open(tmp, "wb") as out:
            while chunk := inp.read(2**20):
                written += len(chunk)
                if written > limit:
                    raise LogError(f"packed log {str(source)!r} inflates to more than {limit:,} bytes; not unpacked")
                digest.update(chunk)
                out.write(chunk)
            if expected is not None and digest.hexdigest() != expected:
                raise LogError(
                    f"packed log {str(source)!r} does not hold the log recorded in {recorded_hash(path).name} "
                    f"(sha256 {digest.hexdigest()[:12]}..., recorded {expected[:12]}...); not unpacked"
                )
    except (lzma.LZMAError, EOFError) as err:
        raise LogError(f"packed log {str(source)!r} cannot be read ({err})") from None
    stamp = source.stat()  # the log is as new as its packed copy: not changed since (``stale``)
    os.utime(path, ns=(stamp.st_atime_ns, stamp.st_mtime_ns))
    return True


def stale(path: str | Path) -> bool:
    """Whether log ``path`` has a packed copy older than itself (appended to since it was
    packed or unpacked)."""
    path = Path(path)
    source = packed(path)
    return source.is_file() and path.is_file() and path.stat().st_mtime_ns > source.stat().st_mtime_ns


def open_text(path: str | Path) -> IO[str]:
    """Log ``path`` opened for reading as text: the file, or its packed copy when only that is
    there (nothing is written)."""
    path = Path(path)
    if not path.exists() and packed(path).is_file():
        return lzma.open(packed(path), "rt")
    return open(path)


def pack(path: str | Path) -> Path:
    """Write the packed copy of log ``path`` (atomically), then the log's SHA-256 beside it
    (``recorded_hash``), and return the packed copy. (Killed between the two, the next
    ``unpack`` refuses the pair rather than trust it.)"""
    path = Path(path)
    target = packed(path)
    digest = hashlib.sha256()
    with open(path, "rb") as inp, atomic_path(target) as tmp, lzma.open(tmp, "wb", preset=6) as out:
        while chunk := inp.read(2**20):
            digest.update(chunk)
            out.write(chunk)
    record_hash(path, digest.hexdigest())
    return target


def record_key(record: dict[str, Any]) -> tuple[Any, ...]:
    return tuple(record.get(field) for field in KEY_FIELDS)


#: Key fields every record has, and the types they must be.
REQUIRED_KEYS: dict[str, type] = {"protocol": str, "policy": str, "scenario": str, "seed": int}
#: Key fields a record may leave out (records of early protocols), and the types they may be.
OPTIONAL_KEYS: dict[str, tuple[type, ...]] = {
    "checkpoint": (str, type(None)),
    "suite": (str, type(None)),
    "backend": (str,),
    "revision": (str, type(None)),
}
#: Metrics every record has (the tables count them), and the metrics that are booleans.
REQUIRED_METRICS = ("success", "collisions")
BOOLEAN_METRICS = frozenset({"success"})
#: Longest text of a key field.
MAX_KEY_TEXT = 1000


def check_record(record: Any, where: str) -> dict[str, Any]:
    """``record`` if it is an episode record, else a ``LogError`` naming ``where``: an object
    with the key fields of the right types (``REQUIRED_KEYS``, ``OPTIONAL_KEYS``; a seed is a
    non-negative integer) and metrics that are finite numbers, booleans where boolean
    (``BOOLEAN_METRICS``), with ``REQUIRED_METRICS`` among them and a success rate in 0..1."""
    if not isinstance(record, dict):
        raise LogError(f"{where} is not a record (a JSON object), got a {type(record).__name__}")
    missing = [f for f in (*REQUIRED_KEYS, "metrics") if f not in record]
    if missing:
        raise LogError(f"{where} has no {', '.join(missing)}")
    for name, kind in REQUIRED_KEYS.items():
        value = record[name]
        if not isinstance(value, kind) or isinstance(value, bool):
            raise LogError(f"{where}: {name} must be a {kind.__name__}, got {_shown(value)}")
    for name, kinds in OPTIONAL_KEYS.items():
        if name in record and (not isinstance(record[name], kinds) or isinstance(record[name], bool)):
            allowed = " or ".join("null" if k is type(None) else k.__name__ for k in kinds)
            raise LogError(f"{where}: {name} must be a {allowed}, got {_shown(record[name])}")
    for name in (*REQUIRED_KEYS, *OPTIONAL_KEYS):
        if isinstance(record.get(name), str) and not 0 < len(record[name]) <= MAX_KEY_TEXT:
            raise LogError(f"{where}: {name} must be 1..{MAX_KEY_TEXT} characters, got {len(record[name])}")
    if record["seed"] < 0:
        raise LogError(f"{where}: seed must be >= 0, got {record['seed']}")
    _check_metrics(record["metrics"], where)
    return record


def _check_metrics(metrics: Any, where: str) -> None:
    if not isinstance(metrics, dict):
        raise LogError(f"{where}: metrics must be an object, got a {type(metrics).__name__}")
    absent = [m for m in REQUIRED_METRICS if m not in metrics]
    if absent:
        raise LogError(f"{where}: metrics has no {', '.join(absent)}")
    for name, value in metrics.items():
        if name in BOOLEAN_METRICS:
            if not isinstance(value, bool):
                raise LogError(f"{where}: metric {name!r} must be true or false, got {_shown(value)}")
        elif isinstance(value, bool) or not isinstance(value, Real):
            raise LogError(f"{where}: metric {name!r} must be a number, got {_shown(value)}")
        elif not math.isfinite(value):
            raise LogError(f"{where}: metric {name!r} must be a finite number, got {value!r}")
    rate = metrics.get("success_rate")
    if rate is not None and not 0 <= rate <= 1:
        raise LogError(f"{where}: metric 'success_rate' must lie in 0..1, got {rate!r}")


def _shown(value: Any) -> str:
    """``value`` for a message: its repr, cut to 80 characters."""
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


class EpisodeLog:
    """Append-only JSON-lines file of episode records, locked for one writer (see the module
    docstring). Use as a context manager, or call ``close()``, to release the lock."""

    def __init__(self, path: str | Path, lock_timeout: float = LOCK_TIMEOUT) -> None:
        self.path = Path(path)
        if self.path.exists() and not self.path.is_file():
            raise LogError(f"episode log {str(self.path)!r} is not a regular file")
        unpack(self.path)  # a packed log alone (a fresh clone's committed results)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._handle: IO[bytes] | None = open(self.path, "a+b")
        except OSError as err:
            raise LogError(f"episode log {str(self.path)!r} cannot be written: {err.strerror or err}") from None
        self._lock(lock_timeout)
        self.set_aside = 0
        self.duplicates = 0
        self.records: list[dict[str, Any]] = self._load()
        self._keys = {record_key(r) for r in self.records}

    def _lock(self, timeout: float) -> None:
        assert self._handle is not None
        deadline = time.monotonic() + timeout
        while True:
            try:
                fcntl.flock(self._handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
                return
            except BlockingIOError:
                if time.monotonic() >= deadline:
                    self.close()
                    raise LogError(
                        f"episode log {str(self.path)!r} is being written by another process (waited {timeout:g} s); "
                        "let it finish or write to another folder"
                    ) from None
                time.sleep(0.05)

    def _load(self) -> list[dict[str, Any]]:
        data = self.path.read_bytes()
        end = data.rfind(b"\n") + 1
        if end < len(data):  # a last line without its newline
            self._repair(data[end:])
            data = self.path.read_bytes()
            end = len(data)
        records: list[dict[str, Any]] = []
        seen: set[tuple[Any, ...]] = set()
        for number, line in enumerate(data[:end].splitlines(), start=1):
            if not line.strip():
                continue
            where = f"{self.path}: line {number}"
            try:
                parsed = json.loads(line)
            except (ValueError, RecursionError) as err:  # ValueError: JSON's, or an integer too long to read
                raise LogError(f"{where} is not a JSON record ({type(err).__name__}); fix or remove it") from None
            record = check_record(parsed, where)
            key = record_key(record)
            if key in seen:
                self.duplicates += 1
                continue
            seen.add(key)
            records.append(record)
        return records

    def _repair(self, tail: bytes) -> None:
        """A last line without its newline: complete, it gets the newline; else it moves to
        ``<log>.corrupt`` and is cut from the log."""
        assert self._handle is not None
        try:
            check_record(json.loads(tail), "the last line")
            self._write(b"\n")
            return
        except (ValueError, RecursionError):
            pass
        with open(self.path.with_name(self.path.name + ".corrupt"), "ab") as corrupt:
            corrupt.write(tail + b"\n")
            corrupt.flush()
            os.fsync(corrupt.fileno())
        self._handle.truncate(self.path.stat().st_size - len(tail))
        self._handle.flush()
        os.fsync(self._handle.fileno())
        self.set_aside += 1

    def _write(self, data: bytes) -> None:
        assert self._handle is not None
        self._handle.write(data)
        self._handle.flush()
        os.fsync(self._handle.fileno())

    def __contains__(self, key: tuple[Any, ...]) -> bool:
        return key in self._keys

    def append(self, record: dict[str, Any]) -> None:
        """Append one record (a duplicate of a logged episode is skipped)."""
        if self._handle is None:
            raise LogError(f"episode log {str(self.path)!r} is closed")
        key = record_key(record)
        if key in self._keys:
            return
        self._write((json.dumps(record, sort_keys=True) + "\n").encode())
        self.records.append(record)
        self._keys.add(key)

    def close(self) -> None:
        """Release the lock (records already appended are on disk)."""
        if self._handle is not None:
            self._handle.close()
            self._handle = None

    def __enter__(self) -> EpisodeLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

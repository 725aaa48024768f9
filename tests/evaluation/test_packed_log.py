"""A log kept packed (``episodes.jsonl.xz``): unpacked on use, repacked by the leaderboard."""

from __future__ import annotations

import hashlib
import json
import lzma
from pathlib import Path

import pytest

from cellular_ants_env.cli import main as cli
from cellular_ants_env.evaluation.log import (
    EpisodeLog,
    LogError,
    open_text,
    pack,
    packed,
    recorded_hash,
    stale,
    unpack,
)


def _lines(n: int) -> bytes:
    return b"".join(b'{"n": %d, "text": "%s"}\n' % (k, b"x" * (k % 7)) for k in range(n))


def test_pack_then_unpack_gives_the_same_bytes(tmp_path: Path) -> None:
    log = tmp_path / "episodes.jsonl"
    log.write_bytes(_lines(500))
    assert pack(log) == packed(log) == tmp_path / "episodes.jsonl.xz"
    assert lzma.decompress(packed(log).read_bytes()) == _lines(500)
    assert not unpack(log)  # the log is there: nothing to do
    log.unlink()
    assert unpack(log) and log.read_bytes() == _lines(500)
    assert sorted(p.name for p in tmp_path.iterdir()) == [  # no temporary left
        "episodes.jsonl",
        "episodes.jsonl.sha256",
        "episodes.jsonl.xz",
    ]


def test_pack_records_the_logs_hash_and_unpack_holds_the_copy_to_it(tmp_path: Path) -> None:
    log = tmp_path / "episodes.jsonl"
    log.write_bytes(_lines(40))
    pack(log)
    # sha256sum's line, for `xz -dk` then `sha256sum -c episodes.jsonl.sha256`
    assert recorded_hash(log).read_text() == f"{hashlib.sha256(_lines(40)).hexdigest()}  episodes.jsonl\n"
    log.unlink()
    packed(log).write_bytes(lzma.compress(_lines(39)))  # a copy that is not the recorded log
    with pytest.raises(LogError, match=r"does not hold the log recorded in episodes.jsonl.sha256"):
        unpack(log)
    assert not log.exists() and sorted(p.name for p in tmp_path.iterdir()) == [
        "episodes.jsonl.sha256",
        "episodes.jsonl.xz",
    ]
    recorded_hash(log).write_text("not a hash line\n")
    with pytest.raises(LogError, match="not a sha256sum line for episodes.jsonl"):
        unpack(log)
    recorded_hash(log).unlink()  # a copy packed before hashes were recorded still unpacks
    assert unpack(log) and log.read_bytes() == _lines(39)


def test_open_text_reads_the_packed_copy_without_writing(tmp_path: Path) -> None:
    log = tmp_path / "episodes.jsonl"
    log.write_bytes(_lines(3))
    pack(log)
    log.unlink()
    with open_text(log) as handle:
        assert [json.loads(line)["n"] for line in handle] == [0, 1, 2]
    assert not log.exists()


def test_a_packed_log_that_inflates_too_far_or_is_broken_is_refused_whole(tmp_path: Path) -> None:
    log = tmp_path / "episodes.jsonl"
    packed(log).write_bytes(lzma.compress(b"\n" * 5000))
    with pytest.raises(LogError, match="inflates to more than 1,000 bytes"):
        unpack(log, limit=1000)
    assert not log.exists()
    packed(log).write_bytes(b"not xz at all")
    with pytest.raises(LogError, match="cannot be read"):
        EpisodeLog(log)
    assert not log.exists() or log.read_bytes() == b""


def quick_greedy_leaderboard(out: Path) -> list[str]:
    """The command line of a quick protocol-1 leaderboard of ``greedy`` into ``out``."""
    argv = ["leaderboard", "--quick", "--protocol", "1", "--policies", "greedy", "--workers", "1"]
    return [*argv, "--out", str(out), "--no-progress", "--no-plots"]


def test_the_leaderboard_resumes_from_a_packed_log_and_repacks_it(tmp_path: Path) -> None:
    out = tmp_path / "lb"
    argv = quick_greedy_leaderboard(out)
    assert cli(argv) == 0
    log = out / "episodes.jsonl"
    first = log.read_bytes()
    pack(log)
    log.unlink()  # as in a fresh clone: the packed copy alone
    assert cli(argv) == 0
    assert log.read_bytes() == first  # unpacked, nothing ran again
    argv[argv.index("greedy")] = "random"
    assert cli(argv) == 0  # a new policy: its episodes appended, the packed copy refreshed
    assert lzma.decompress(packed(log).read_bytes()) == log.read_bytes() != first
    assert log.read_bytes().startswith(first)


def test_a_run_that_appends_nothing_leaves_the_packed_copy_alone(tmp_path: Path) -> None:
    out = tmp_path / "lb"
    argv = quick_greedy_leaderboard(out)
    assert cli(argv) == 0
    log = out / "episodes.jsonl"
    pack(log)
    log.unlink()
    assert unpack(log) and not stale(log)  # unpacked: as new as its packed copy
    before = packed(log).stat().st_mtime_ns
    assert cli(argv) == 0  # every episode logged: nothing appended, nothing repacked
    assert packed(log).stat().st_mtime_ns == before

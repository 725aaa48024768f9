"""Checkpoints that would exhaust memory or time, or that escape as tracebacks: zip bombs (an
entry inflating far beyond its size, refused before it is inflated), JSON nested too deep or
with integers too long to read, sidecars that are no object, weights that are not finite real
numbers. Each ends in one ``CheckpointError`` line naming the file."""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path
from typing import Any

import pytest

torch = pytest.importorskip("torch")

from cellular_ants_env.training.checkpoint import CheckpointError, read_checkpoint  # noqa: E402
from cellular_ants_env.training.network import MAX_JSON_BYTES, MAX_WEIGHTS_BYTES  # noqa: E402
from cellular_ants_env.training.policy import SHIPPED  # noqa: E402


def rewrite(tmp_path: Path, replace: dict[str, Any], name: str = "x.zip") -> Path:
    """The shipped checkpoint with entries replaced: bytes, or a callable writing into the entry."""
    out = tmp_path / name
    with zipfile.ZipFile(SHIPPED) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        for entry in src.namelist():
            content = replace.get(entry, src.read(entry))
            if callable(content):
                with dst.open(entry, "w") as handle:
                    content(handle)
            else:
                dst.writestr(entry, content)
    return out


def zeros(count: int) -> Any:
    def write(handle: Any) -> None:
        chunk = bytes(2**20)
        for _ in range(count // len(chunk)):
            handle.write(chunk)

    return write


def one_line(path: Path, named: Path | None = None) -> str:
    """The error reading ``path``: one line naming ``named`` (the checkpoint by default)."""
    with pytest.raises(CheckpointError) as err:
        read_checkpoint(path)
    message = str(err.value)
    assert "\n" not in message and str(named or path) in message
    return message


@pytest.mark.parametrize(("entry", "limit"), [("policy.pth", MAX_WEIGHTS_BYTES), ("data", MAX_JSON_BYTES)])
def test_an_entry_that_inflates_beyond_its_limit_is_refused_before_inflating(
    tmp_path: Path, entry: str, limit: int
) -> None:
    bomb = rewrite(tmp_path, {entry: zeros(limit + 2**20)})
    with zipfile.ZipFile(bomb) as archive:
        assert archive.getinfo(entry).compress_size < limit // 50  # a bomb: small on disk
    assert f"entry {entry!r} inflates to {limit + 2**20:,} bytes; at most {limit:,} are read" in one_line(bomb)


def test_a_directory_that_understates_an_entry_does_not_let_more_through(tmp_path: Path) -> None:
    path = rewrite(tmp_path, {"data": zeros(MAX_JSON_BYTES + 2**20)})
    raw = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as archive:
        info = archive.getinfo("data")
    # the central directory's uncompressed size of 'data', set to 100 bytes
    start = 0
    while True:
        central = raw.find(b"PK\x01\x02", start)
        name_len = int.from_bytes(raw[central + 28 : central + 30], "little")
        if raw[central + 46 : central + 46 + name_len] == b"data":
            break
        start = central + 4
    assert int.from_bytes(raw[central + 24 : central + 28], "little") == info.file_size
    raw[central + 24 : central + 28] = (100).to_bytes(4, "little")
    path.write_bytes(bytes(raw))
    message = one_line(path)
    assert "entry 'data'" in message  # a bad CRC or a too-long read, never the whole inflated entry


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"[" * 100_000 + b"]" * 100_000, "nested too deep"),
        (b'{"n": ' + b"7" * 5000 + b"}", "cannot be read as JSON"),
        (b"\xff\xfe", "is not JSON"),
    ],
)
def test_data_json_that_cannot_be_read_is_one_line(tmp_path: Path, content: bytes, message: str) -> None:
    assert message in one_line(rewrite(tmp_path, {"data": content}))


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("[" * 100_000 + "]" * 100_000, "nested too deep"),
        ("[1, 2]", "is not a JSON object"),
        ('{"algorithm": ["ppo"]}', "algorithm must be one of"),
        ('{"algorithm": "' + "7" * 10 + '"}', "algorithm must be one of"),
    ],
)
def test_a_sidecar_that_cannot_be_read_is_one_line(tmp_path: Path, content: str, message: str) -> None:
    path = rewrite(tmp_path, {})
    path.with_suffix(".json").write_text(content)
    assert message in one_line(path, named=path.with_suffix(".json"))


def weights_with(change: Any) -> bytes:
    with zipfile.ZipFile(SHIPPED) as src:
        state = torch.load(io.BytesIO(src.read("policy.pth")), weights_only=True)
    key = "action_net.weight"
    state[key] = change(state[key])
    buffer = io.BytesIO()
    torch.save(state, buffer)
    return buffer.getvalue()


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda w: w.to(torch.complex64), "not real floating-point numbers"),
        (lambda w: w.to(torch.int64), "not real floating-point numbers"),
        (lambda w: torch.where(w > 0, torch.nan, w), "NaN or infinite"),
        (lambda w: torch.full_like(w, torch.inf), "NaN or infinite"),
        (lambda w: [1, 2, 3], "not a tensor"),
    ],
)
def test_weights_that_are_not_finite_real_numbers_are_refused(tmp_path: Path, change: Any, message: str) -> None:
    assert message in one_line(rewrite(tmp_path, {"policy.pth": weights_with(change)}))


def test_the_shipped_checkpoint_still_reads(tmp_path: Path) -> None:
    net = read_checkpoint(rewrite(tmp_path, {}))
    assert net.n_actions == 9 and json.loads(SHIPPED.with_suffix(".json").read_text())

"""The compiled kernels' disk cache: numba unpickles a cache index before it checks anything, so
a planted index runs code. The cache lives in a private directory of the user; numba's default
(the ``__pycache__`` beside the module, shared by everyone using the install) and a
``NUMBA_CACHE_DIR`` someone else can write are never read."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytest.importorskip("numba")

ROOT = Path(__file__).resolve().parents[2]

MODULE = """
from cellular_ants_env.core.jit import jit


@jit
def twice(x):
    return 2 * x
"""


class Payload:
    """Unpickling it creates the file ``marker`` (the code a planted index would run)."""

    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self) -> tuple[object, tuple[str, str]]:
        return (open, (self.marker, "a"))


def run(code: str, env: dict[str, str], cwd: Path) -> subprocess.CompletedProcess[str]:
    full = {**os.environ, "PYTHONPATH": f"{cwd}{os.pathsep}{ROOT}", **env}
    full.pop("NUMBA_DISABLE_JIT", None)
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], env=full, cwd=cwd, capture_output=True, text=True, timeout=300
    )


def private(path: Path) -> Path:
    path.mkdir(parents=True, exist_ok=True)
    path.chmod(0o700)
    return path


def index_files(cache: Path) -> list[Path]:
    return sorted(cache.rglob("*.nbi"))


def plant(index: Path, marker: Path) -> None:
    index.parent.mkdir(parents=True, exist_ok=True)
    index.write_bytes(pickle.dumps(Payload(marker)))


@pytest.fixture
def module(tmp_path: Path) -> Path:
    """A module with one kernel decorated by our ``jit``, compiled once into a private cache."""
    home = tmp_path / "code"
    home.mkdir()
    (home / "tinykernel.py").write_text(MODULE)
    warm = run(
        "import tinykernel; assert tinykernel.twice(3) == 6", {"NUMBA_CACHE_DIR": str(private(tmp_path / "warm"))}, home
    )
    assert warm.returncode == 0, warm.stderr
    assert index_files(tmp_path / "warm"), "the private cache holds the compiled kernel's index"
    return home


@pytest.mark.slow  # compiles a kernel in subprocesses (a few seconds)
def test_a_payload_in_numbas_default_place_beside_the_module_is_not_read(module: Path, tmp_path: Path) -> None:
    marker = tmp_path / "ran"
    (name,) = {p.name for p in index_files(tmp_path / "warm")}
    plant(module / "__pycache__" / name, marker)  # where numba's in-tree locator would look
    out = run(
        "import tinykernel; print(tinykernel.twice(4))", {"XDG_CACHE_HOME": str(private(tmp_path / "xdg"))}, module
    )
    assert out.returncode == 0 and out.stdout.strip() == "8", out.stderr
    assert not marker.exists()
    assert index_files(tmp_path / "xdg" / "cellular-ants" / "numba")  # it cached in the private default
    assert oct((tmp_path / "xdg" / "cellular-ants" / "numba").stat().st_mode & 0o777) == "0o700"


@pytest.mark.slow  # compiles a kernel in subprocesses (a few seconds)
def test_a_shared_numba_cache_dir_is_refused_and_its_payload_not_read(module: Path, tmp_path: Path) -> None:
    marker = tmp_path / "ran"
    shared = tmp_path / "shared"
    for index in index_files(tmp_path / "warm"):
        plant(shared / index.relative_to(tmp_path / "warm"), marker)
    shared.chmod(0o777)  # e.g. a cluster's common NUMBA_CACHE_DIR
    out = run("import tinykernel; print(tinykernel.twice(5))", {"NUMBA_CACHE_DIR": str(shared)}, module)
    assert out.returncode == 0 and out.stdout.strip() == "10", out.stderr
    assert not marker.exists()
    assert "NUMBA_CACHE_DIR is not private" in out.stderr and "writable by group or others" in out.stderr


@pytest.mark.slow  # compiles a kernel in subprocesses (a few seconds)
def test_the_payload_is_real_a_private_cache_of_ones_own_is_trusted(module: Path, tmp_path: Path) -> None:
    # the control: the same planted index in a directory only this user can write does run (numba
    # trusts its cache), which is why the cache must be a directory nobody else can write
    marker = tmp_path / "ran"
    mine = private(tmp_path / "mine")
    for index in index_files(tmp_path / "warm"):
        plant(mine / index.relative_to(tmp_path / "warm"), marker)
    out = run("import tinykernel; print(tinykernel.twice(6))", {"NUMBA_CACHE_DIR": str(mine)}, module)
    assert out.returncode == 0 and out.stdout.strip() == "12", out.stderr
    assert marker.exists()


def test_a_directory_is_private_only_if_nobody_else_can_write_it_or_replace_it(tmp_path: Path) -> None:
    from cellular_ants_env.core.jit import unsafe_because

    home = private(tmp_path / "a" / "cache")
    (tmp_path / "a").chmod(0o755)
    assert unsafe_because(home) is None
    home.chmod(0o770)
    assert "writable by group or others (mode 770)" in str(unsafe_because(home))
    home.chmod(0o700)
    (tmp_path / "a").chmod(0o777)
    assert "parent" in str(unsafe_because(home)) and "without the sticky bit" in str(unsafe_because(home))
    (tmp_path / "a").chmod(0o1777)  # like /tmp: others cannot rename what they do not own
    assert unsafe_because(home) is None
    (tmp_path / "a").chmod(0o755)
    link = tmp_path / "link"
    link.symlink_to(home)
    assert "not a directory" in str(unsafe_because(link))
    if os.getuid() == 0:  # only root can give a directory away
        os.chown(home, 65534, -1)
        assert "belongs to uid 65534" in str(unsafe_because(home))


@pytest.mark.slow  # compiles a kernel in subprocesses (a few seconds)
def test_the_first_compile_is_announced_on_a_terminal_only(module: Path, tmp_path: Path) -> None:
    code = """
import sys, tinykernel
from cellular_ants_env.core.jit import will_compile
print(will_compile(tinykernel.twice), tinykernel.twice(2), will_compile(tinykernel.twice))
"""
    fresh = run(code, {"NUMBA_CACHE_DIR": str(private(tmp_path / "fresh"))}, module)
    assert fresh.stdout.split() == ["True", "4", "False"], fresh.stderr  # compiled on its first call
    warm = run(code, {"NUMBA_CACHE_DIR": str(tmp_path / "warm")}, module)
    assert warm.stdout.split() == ["False", "4", "False"], warm.stderr  # the cache holds it

"""numba, when it is installed (the ``fast`` extra): :data:`AVAILABLE` and the :func:`jit` decorator.

Kernels are compiled on first use in a process and cached on disk in a private directory of the
user (:func:`cache_directory`): ``$NUMBA_CACHE_DIR`` when it is set, else
``${XDG_CACHE_HOME:-~/.cache}/cellular-ants/numba``, created ``0700``. numba reads a cache
index with ``pickle.load`` before it checks anything, so whoever can write the cache directory
can run code in the next process that steps the env: a directory owned by someone else, or
writable by group or others (or below a parent they could replace it from), is refused with a
warning and the kernels compile in every process instead. numba's own default, the
``__pycache__`` next to the module (shared by everyone who uses the install), is never used.
Without numba :func:`jit` returns the function itself, so every kernel also runs as plain
Python (as it does under ``NUMBA_DISABLE_JIT=1``).
"""

from __future__ import annotations

import functools
import os
import stat
import sys
import warnings
from pathlib import Path
from typing import Any, Final

try:
    import numba

    AVAILABLE: Final[bool] = True
except ImportError:  # pragma: no cover - exercised on installs without the fast extra
    numba = None  # type: ignore[assignment]
    AVAILABLE = False  # type: ignore[misc]


#: numba's options for every kernel (``cache`` aside).
OPTIONS: Final[dict[str, Any]] = {"nogil": True, "inline": "always"}
#: Mode bits that let someone other than the owner change a directory's entries.
SHARED_WRITE: Final[int] = stat.S_IWGRP | stat.S_IWOTH


def default_cache_root() -> Path:
    """``${XDG_CACHE_HOME:-~/.cache}/cellular-ants/numba``."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "cellular-ants" / "numba"


def unsafe_because(path: Path) -> str | None:
    """Why someone other than this user could write into directory ``path`` (None: nobody can):
    it is not a directory or is a symbolic link, is owned by another user, is writable by group
    or others, or one of its parents is (without the sticky bit) or belongs to a user other than
    this one or root. Always None where the system has no user ids (Windows)."""
    if not hasattr(os, "getuid"):  # pragma: no cover - POSIX only
        return None
    uid = os.getuid()
    info = os.lstat(path)
    if stat.S_ISLNK(info.st_mode) or not stat.S_ISDIR(info.st_mode):
        return f"{path} is not a directory (or is a symbolic link)"
    if info.st_uid != uid:
        return f"{path} belongs to uid {info.st_uid}, not to this user (uid {uid})"
    if info.st_mode & SHARED_WRITE:
        return f"{path} is writable by group or others (mode {stat.S_IMODE(info.st_mode):o}); make it 700"
    for parent in Path(os.path.abspath(path)).parents:
        up = os.stat(parent)
        if up.st_uid not in (uid, 0):
            return f"its parent {parent} belongs to uid {up.st_uid}, who could replace it"
        if up.st_mode & SHARED_WRITE and not up.st_mode & stat.S_ISVTX:
            return f"its parent {parent} is writable by group or others without the sticky bit"
    return None


@functools.cache
def cache_directory() -> str | None:
    """The private directory the compiled kernels are cached in (see the module docstring), or
    None (no disk cache: each process compiles) where it cannot be made or is not private."""
    given = os.environ.get("NUMBA_CACHE_DIR")
    path = Path(given) if given else default_cache_root()
    try:
        if not path.exists():  # made private; one that exists is checked as it is
            path.parent.mkdir(parents=True, exist_ok=True)
            path.mkdir(mode=0o700)
        reason = unsafe_because(path)
    except OSError as err:
        reason = f"{path}: {err.strerror or err}"
    if reason is not None:
        origin = "NUMBA_CACHE_DIR" if given else "the kernel cache"
        warnings.warn(
            f"{origin} is not private ({reason}); the grid kernels compile in every process instead of "
            "loading compiled code that someone else could have written",
            RuntimeWarning,
            stacklevel=3,
        )
        return None
    return str(path)


def jit(fn: Any) -> Any:
    """``fn`` compiled on first call and cached in :func:`cache_directory` (compiled in every
    process where there is none); ``fn`` itself without numba.

    A call from one compiled function to another is inlined (numba's ``inline="always"``): a
    call that is not passes every array of its arguments through reference counting, which for
    bundles of arrays called once per robot cost more than the work."""
    if not AVAILABLE:
        return fn
    directory = cache_directory()
    if directory is None:
        return numba.njit(cache=False, **OPTIONS)(fn)
    config: Any = numba.config  # numba's settings module (its attributes are set at import)
    saved = config.CACHE_DIR
    config.CACHE_DIR = directory  # numba's first locator: the user-provided directory
    try:
        return numba.njit(cache=True, **OPTIONS)(fn)
    except RuntimeError:  # "cannot cache function ...: no locator available"
        return numba.njit(cache=False, **OPTIONS)(fn)
    finally:
        config.CACHE_DIR = saved


def will_compile(dispatcher: Any) -> bool:
    """Whether the first call of compiled ``dispatcher`` compiles it (nothing compiled in this
    process and no cache index on disk), as far as numba lets one see."""
    if not AVAILABLE or getattr(dispatcher, "signatures", None):
        return False
    index = getattr(getattr(getattr(dispatcher, "_cache", None), "_cache_file", None), "_index_path", None)
    return index is None or not os.path.exists(index)


def announce_compile(dispatcher: Any, what: str) -> None:
    """One line on an interactive stderr before ``dispatcher`` compiles (it takes seconds)."""
    if will_compile(dispatcher) and sys.stderr.isatty():
        where = cache_directory()
        then = f"then cached in {where}" if where else "in every process: no private cache directory"
        sys.stderr.write(f"compiling {what} (once, about 10-30 s; {then})\n")
        sys.stderr.flush()


def jitable(fn: Any) -> Any:
    """``fn`` callable both from compiled code (compiled inline there) and from Python (as plain
    Python, returning Python objects: nothing compiled is boxed on the way back)."""
    if not AVAILABLE:
        return fn
    from numba.extending import register_jitable

    return register_jitable(fn)


__all__ = [
    "AVAILABLE",
    "announce_compile",
    "cache_directory",
    "default_cache_root",
    "jit",
    "jitable",
    "unsafe_because",
    "will_compile",
]

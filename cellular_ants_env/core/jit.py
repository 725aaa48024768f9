"""numba, when it is installed (the ``fast`` extra): :data:`AVAILABLE` and the :func:`jit` decorator.

Kernels are compiled on first use in a process and cached on disk next to their module
(``__pycache__``; where that is not writable, numba's user-wide cache directory;
``NUMBA_CACHE_DIR`` overrides both). Without numba :func:`jit` returns the function itself,
so every kernel also runs as plain Python (as it does under ``NUMBA_DISABLE_JIT=1``).
"""

from __future__ import annotations

from typing import Any, Final

try:
    import numba

    AVAILABLE: Final[bool] = True
except ImportError:  # pragma: no cover - exercised on installs without the fast extra
    numba = None  # type: ignore[assignment]
    AVAILABLE = False  # type: ignore[misc]


#: numba's options for every kernel (``cache`` aside).
OPTIONS: Final[dict[str, Any]] = {"nogil": True, "inline": "always"}


def jit(fn: Any) -> Any:
    """``fn`` compiled on first call and cached on disk; where no cache directory is writable
    (numba then refuses ``cache=True``) compiled in every process instead; ``fn`` itself
    without numba.

    A call from one compiled function to another is inlined (numba's ``inline="always"``): a
    call that is not passes every array of its arguments through reference counting, which for
    bundles of arrays called once per robot cost more than the work."""
    if not AVAILABLE:
        return fn
    try:
        return numba.njit(cache=True, **OPTIONS)(fn)
    except RuntimeError:  # "cannot cache function ...: no locator available"
        return numba.njit(cache=False, **OPTIONS)(fn)


def jitable(fn: Any) -> Any:
    """``fn`` callable both from compiled code (compiled inline there) and from Python (as plain
    Python, returning Python objects: nothing compiled is boxed on the way back)."""
    if not AVAILABLE:
        return fn
    from numba.extending import register_jitable

    return register_jitable(fn)


__all__ = ["AVAILABLE", "jit", "jitable"]

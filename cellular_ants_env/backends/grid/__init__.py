"""The grid backend: the paper's cellular automaton (the numpy path, and the compiled kernel with numba)."""

from cellular_ants_env.backends.grid.backend import GridBackend

__all__ = ["GridBackend"]

"""The grid backend: the paper's cellular automaton (numpy only)."""

from cellular_ants_env.backends.grid.backend import GridBackend

__all__ = ["GridBackend"]

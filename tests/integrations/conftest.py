"""Integration tests with the MARL libraries researchers bring (the ``integrations`` extra).

Each test uses the library's own documented way of consuming a PettingZoo env, on our env as it
is (default arguments), and asserts what a user would notice: the episode reached its end, the
rewards are finite, the step counts add up. A test is skipped only when its library is not
installed; CI installs them all.
"""

from __future__ import annotations

import os

import pytest


@pytest.fixture(autouse=True)
def one_torch_thread() -> None:
    """Torch's default threads make these runs up to 10x slower on a small shared machine."""
    torch = pytest.importorskip("torch")
    torch.set_num_threads(1)
    os.environ.setdefault("OMP_NUM_THREADS", "1")

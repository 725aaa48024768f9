"""A recurrent actor in numpy (an encoder layer, a GRU cell, an action layer) and its checkpoint
file, written and read without pickle.

The network, for a robot's observation ``x`` (the fields it was trained on) and its memory ``h``
(zeros until the robot is released)::

    e  = tanh(W_e x + b_e)
    h' = GRU(e, h)                    # PyTorch's GRU equations, gates in its order (r, z, n)
    logits = W_a [e, h'] + b_a        # the move is the arg-max among the allowed moves

The checkpoint is a zip of ``.npy`` arrays (numpy's ``.npz`` form, whatever its name ends in),
one per entry of :data:`ENTRIES`, with a JSON file beside it (``<name>.json``: ``"algorithm":
"imitation_gru"`` and the ``"observation_layout"``). Reading refuses, with a
:class:`~cellular_ants_env.training.network.CheckpointError` naming the file: another set of
entries, an entry the zip's directory says inflates past ``MAX_WEIGHTS_BYTES``, arrays that need
pickle (``allow_pickle=False``), that are not finite real floats or whose shapes do not fit
each other, and a JSON file that is missing or names another algorithm or no layout.
"""

from __future__ import annotations

import io
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from cellular_ants_env.files import write_bytes
from cellular_ants_env.layout import ObservationLayout
from cellular_ants_env.training.network import (
    MAX_WEIGHTS_BYTES,
    CheckpointError,
    check_fits,
    checked_file,
    layout_in,
    read_sidecar,
)

#: The arrays of a recurrent checkpoint, in the order of the network's layers.
ENTRIES: Final = (
    "encoder_weight",
    "encoder_bias",
    "gru_weight_ih",
    "gru_weight_hh",
    "gru_bias_ih",
    "gru_bias_hh",
    "action_weight",
    "action_bias",
)
#: What the JSON beside a recurrent checkpoint says it is.
ALGORITHM: Final = "imitation_gru"

F32 = npt.NDArray[np.float32]


def _sigmoid(v: F32) -> F32:
    out: F32 = 0.5 * (np.tanh(0.5 * v) + 1.0)  # the same function, without overflow for large |v|
    return out


@dataclass(frozen=True, eq=False)
class RecurrentNetwork:
    """A recurrent actor: ``step`` maps observations and memories to logits and new memories."""

    path: str
    arrays: dict[str, F32] = field(repr=False)
    layout: tuple[tuple[str, int], ...]
    #: trained on the moves the masks allow: acts among them
    masked: bool = True

    @property
    def hidden(self) -> int:
        return int(self.arrays["gru_bias_hh"].shape[0] // 3)

    @property
    def observation_size(self) -> int:
        return int(self.arrays["encoder_weight"].shape[1])

    @property
    def n_actions(self) -> int:
        return int(self.arrays["action_weight"].shape[0])

    def initial(self, n: int) -> F32:
        """The memory of ``n`` robots not yet released: zeros."""
        return np.zeros((n, self.hidden), dtype=np.float32)

    def step(self, x: F32, h: F32) -> tuple[F32, F32]:
        """The logits ``(K, moves)`` and the new memories ``(K, hidden)`` for observations ``x``
        ``(K, observation_size)`` and memories ``h`` ``(K, hidden)``."""
        a = self.arrays
        e = np.tanh(x @ a["encoder_weight"].T + a["encoder_bias"])
        gi = e @ a["gru_weight_ih"].T + a["gru_bias_ih"]
        gh = h @ a["gru_weight_hh"].T + a["gru_bias_hh"]
        n_h = self.hidden
        r = _sigmoid(gi[:, :n_h] + gh[:, :n_h])
        z = _sigmoid(gi[:, n_h : 2 * n_h] + gh[:, n_h : 2 * n_h])
        n = np.tanh(gi[:, 2 * n_h :] + r * gh[:, 2 * n_h :])
        new_h = ((1.0 - z) * n + z * h).astype(np.float32)
        logits = np.concatenate([e, new_h], axis=1) @ a["action_weight"].T + a["action_bias"]
        return logits.astype(np.float32), new_h

    def fields(self) -> tuple[tuple[str, int], ...]:
        return self.layout

    def check_fits(self, layout: ObservationLayout) -> npt.NDArray[np.int64]:
        """The columns of ``layout``'s observations the network reads (refused unless they fit)."""
        return check_fits(self.path, self.layout, self.observation_size, self.n_actions, layout, recorded=True)


def expected_shapes(inputs: int, embed: int, hidden: int, actions: int) -> dict[str, tuple[int, ...]]:
    """The shape of each entry for a network of these sizes."""
    return {
        "encoder_weight": (embed, inputs),
        "encoder_bias": (embed,),
        "gru_weight_ih": (3 * hidden, embed),
        "gru_weight_hh": (3 * hidden, hidden),
        "gru_bias_ih": (3 * hidden,),
        "gru_bias_hh": (3 * hidden,),
        "action_weight": (actions, embed + hidden),
        "action_bias": (actions,),
    }


def write_recurrent(path: str | Path, arrays: dict[str, Any]) -> Path:
    """The arrays (every entry of :data:`ENTRIES`, as float32) in one zip, replaced atomically."""
    missing = [e for e in ENTRIES if e not in arrays]
    if missing or set(arrays) - set(ENTRIES):
        raise ValueError(f"arrays: the entries must be exactly {', '.join(ENTRIES)}; missing {missing}")
    buffer = io.BytesIO()
    named: dict[str, Any] = {e: np.ascontiguousarray(arrays[e], dtype=np.float32) for e in ENTRIES}
    np.savez(buffer, **named)
    return write_bytes(path, buffer.getvalue())


def is_recurrent_checkpoint(path: str | Path) -> bool:
    """Whether ``path`` is a zip holding a recurrent actor's arrays (the GRU's weights)."""
    path = Path(path)
    if not path.is_file() or not zipfile.is_zipfile(path):
        return False
    try:
        with zipfile.ZipFile(path) as archive:
            return "gru_weight_ih.npy" in archive.namelist()
    except (zipfile.BadZipFile, OSError):
        return False


def read_recurrent(path: str | Path) -> RecurrentNetwork:
    """The recurrent actor in ``path`` and the layout in the JSON beside it (see the module
    docstring); never unpickles."""
    path, where = checked_file(path)
    try:
        with zipfile.ZipFile(path) as archive:
            infos = archive.infolist()
    except zipfile.BadZipFile:
        raise CheckpointError(f"{where} is not a zip file") from None
    names = sorted(i.filename for i in infos)
    if names != sorted(f"{e}.npy" for e in ENTRIES):
        raise CheckpointError(f"{where}: a recurrent actor holds exactly {', '.join(ENTRIES)}; it holds {names}")
    big = [i.filename for i in infos if i.file_size > MAX_WEIGHTS_BYTES]
    if big:
        raise CheckpointError(f"{where}: entry {big[0]!r} inflates past {MAX_WEIGHTS_BYTES:,} bytes")
    arrays: dict[str, F32] = {}
    try:
        with np.load(path, allow_pickle=False) as archive:
            for entry in ENTRIES:
                value = archive[entry]
                if value.dtype.kind != "f":
                    raise CheckpointError(f"{where}: entry {entry!r} is {value.dtype}, not real floating-point numbers")
                if not np.isfinite(value).all():
                    raise CheckpointError(f"{where}: entry {entry!r} holds NaN or infinite values")
                arrays[entry] = value.astype(np.float32)
    except CheckpointError:
        raise
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as err:  # pickled arrays, damaged entries
        raise CheckpointError(f"{where}: its arrays cannot be read without pickle ({type(err).__name__})") from None
    w_e, b_hh, w_a = arrays["encoder_weight"], arrays["gru_bias_hh"], arrays["action_weight"]
    if w_e.ndim != 2 or w_a.ndim != 2 or b_hh.ndim != 1:
        raise CheckpointError(f"{where}: its encoder and action weights are not matrices, or its GRU bias not a vector")
    shapes = expected_shapes(w_e.shape[1], w_e.shape[0], b_hh.shape[0] // 3, w_a.shape[0])
    wrong = [f"{e} {arrays[e].shape} (expected {s})" for e, s in shapes.items() if arrays[e].shape != s]
    if wrong:
        raise CheckpointError(f"{where}: its arrays do not fit each other: {'; '.join(wrong)}")
    return RecurrentNetwork(str(path), arrays, _layout(path))


def _layout(path: Path) -> tuple[tuple[str, int], ...]:
    """The observation layout of the JSON beside a recurrent checkpoint (required)."""
    meta = path.with_suffix(".json")
    what = f"checkpoint metadata {str(meta)!r}"
    if not meta.is_file():
        raise CheckpointError(f"{what} is missing: a recurrent checkpoint needs its observation layout beside it")
    sidecar = read_sidecar(meta)
    if sidecar.get("algorithm") != ALGORITHM:
        raise CheckpointError(
            f"{what}: algorithm must be {ALGORITHM!r} beside a recurrent actor, got {sidecar.get('algorithm')!r}"
        )
    layout = layout_in(sidecar, meta)
    if not layout:
        raise CheckpointError(f"{what}: observation_layout must be [[field, size], ...]")
    return layout

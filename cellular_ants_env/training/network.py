"""What a checkpoint reader gives: a plain MLP actor (:class:`PolicyNetwork`) read without running
code from the file, and the error a reader raises (:class:`CheckpointError`). Shared by the SB3
reader (:mod:`cellular_ants_env.training.checkpoint`) and the RLlib one
(:mod:`cellular_ants_env.training.rllib_checkpoint`)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from cellular_ants_env.layout import FIELD_SIZES, V2_FIELDS, ObservationLayout
from cellular_ants_env.types import N_ACTIONS

#: Largest checkpoint read (a policy for our observations is well under 1 MB).
MAX_BYTES = 256 * 2**20
#: Largest inflated entry of a checkpoint zip read: the weights (``policy.pth``), the JSON
#: ``data`` entry, and the JSON file beside the checkpoint (checked before inflating, then read
#: with a cap, so a zip bomb costs no more than this).
MAX_WEIGHTS_BYTES = 64 * 2**20
MAX_JSON_BYTES = 4 * 2**20


class CheckpointError(ValueError):
    """A checkpoint that cannot be loaded safely or does not fit the env."""


def parse_json(text: bytes | str, what: str) -> Any:
    """``text`` as JSON, or a one-line ``CheckpointError`` naming ``what`` (not JSON, nested too
    deep, an integer too long to read)."""
    try:
        return json.loads(text)
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise CheckpointError(f"{what} is not JSON") from None
    except RecursionError:
        raise CheckpointError(f"{what} is JSON nested too deep to read") from None
    except ValueError as err:  # e.g. an integer of more digits than Python converts
        raise CheckpointError(f"{what} cannot be read as JSON ({err})") from None


def read_json_file(file: Path, what: str) -> Any:
    """A checkpoint's JSON file (at most ``MAX_JSON_BYTES``) parsed, or ``CheckpointError``."""
    size = file.stat().st_size
    if size > MAX_JSON_BYTES:
        raise CheckpointError(f"{what} has {size:,} bytes; at most {MAX_JSON_BYTES:,} are read")
    return parse_json(file.read_bytes(), what)


def read_sidecar(meta: Path) -> dict[str, Any]:
    """The JSON object beside a checkpoint, or ``CheckpointError``."""
    what = f"checkpoint metadata {str(meta)!r}"
    value = read_json_file(meta, what)
    if not isinstance(value, dict):
        raise CheckpointError(f"{what} is not a JSON object")
    return value


def layout_in(sidecar: dict[str, Any] | None, meta: Path) -> tuple[tuple[str, int], ...] | None:
    """The observation layout recorded in the ``.json`` beside the checkpoint, if any."""
    layout = None if sidecar is None else sidecar.get("observation_layout")
    if layout is None:
        return None
    if not isinstance(layout, list) or not all(
        isinstance(f, list) and len(f) == 2 and isinstance(f[0], str) and isinstance(f[1], int) for f in layout
    ):
        raise CheckpointError(f"checkpoint metadata {str(meta)!r}: observation_layout must be [[field, size], ...]")
    return tuple((name, size) for name, size in layout)


def checked_file(path: str | Path) -> tuple[Path, str]:
    """``path`` and how errors name it (``checkpoint '...'``), once it is a file of at most
    ``MAX_BYTES``; else ``CheckpointError``."""
    path = Path(path)
    where = f"checkpoint {str(path)!r}"
    if not path.is_file():
        raise CheckpointError(f"{where} is not a file")
    if path.stat().st_size > MAX_BYTES:
        raise CheckpointError(f"{where} has {path.stat().st_size} bytes; at most {MAX_BYTES} are read")
    return path, where


@dataclass(frozen=True)
class PolicyNetwork:
    """An MLP actor read from a checkpoint: ``act`` gives the deterministic actions."""

    path: str
    weights: tuple[tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]], ...]  # hidden layers, then actions
    observation_size: int
    n_actions: int
    layout: tuple[tuple[str, int], ...] | None  # from the JSON beside the weights, when there is one
    #: trained with action masks (sb3-contrib's MaskablePPO): acts among the allowed moves only
    masked: bool = False

    def module(self) -> Any:
        """The network as a torch module (linear layers with tanh between, no final activation)."""
        import torch

        layers: list[Any] = []
        for k, (w, b) in enumerate(self.weights):
            linear = torch.nn.Linear(w.shape[1], w.shape[0])
            with torch.no_grad():
                linear.weight.copy_(torch.from_numpy(w))
                linear.bias.copy_(torch.from_numpy(b))
            layers.append(linear)
            if k < len(self.weights) - 1:
                layers.append(torch.nn.Tanh())
        return torch.nn.Sequential(*layers).eval()

    def fields(self) -> tuple[tuple[str, int], ...]:
        """The observation fields the network reads, in order: the layout recorded beside it, or,
        without one, env v0-v2's 51 values (the checkpoints written before env v3)."""
        if self.layout is not None:
            return self.layout
        return V2_FIELDS

    def check_fits(self, layout: ObservationLayout) -> npt.NDArray[np.int64]:
        """The columns of ``layout``'s observations the network reads (its fields, picked by
        name); refuse unless they are all there, their sizes add up to the network's input and
        it acts in ``Discrete(9)``."""
        return check_fits(
            self.path, self.fields(), self.observation_size, self.n_actions, layout, recorded=self.layout is not None
        )


def check_fits(
    path: str,
    fields: tuple[tuple[str, int], ...],
    observation_size: int,
    n_actions: int,
    layout: ObservationLayout,
    *,
    recorded: bool,
) -> npt.NDArray[np.int64]:
    """The columns of ``layout``'s observations a network reading ``fields`` takes; a
    ``CheckpointError`` unless they are all there, their sizes add up to ``observation_size`` and
    the network gives ``N_ACTIONS`` moves (``recorded``: the fields were recorded with it)."""
    size = sum(k for _, k in fields)
    try:
        columns = layout.columns(fields)
    except ValueError as err:
        raise CheckpointError(f"checkpoint {path}: it reads {describe(fields)}: {err}") from None
    if size != observation_size:
        which = "its recorded observation fields"
        if not recorded:
            which = "with no layout recorded beside it, the fields of env v0-v2"
        raise CheckpointError(
            f"checkpoint {path}: its network reads {observation_size} values, but {which} "
            f"({describe(fields)}) hold {size}; this env's observation layout is {describe(FIELD_SIZES)}"
        )
    if n_actions != N_ACTIONS:
        raise CheckpointError(
            f"checkpoint {path}: it has {n_actions} actions; this env's action space is Discrete({N_ACTIONS})"
        )
    return columns


def describe(layout: Any) -> str:
    if isinstance(layout, str):
        return layout
    return ", ".join(f"{name} {size}" for name, size in layout)

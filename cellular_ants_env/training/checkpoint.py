"""Load a learned policy from a checkpoint file without running any code from it.

A leaderboard ranks files other people send in, so loading one for evaluation never unpickles:

* the network's weights are read from the SB3 zip's ``policy.pth`` with
  ``torch.load(..., weights_only=True)`` (tensors only);
* its architecture comes from the weights' shapes and from plain JSON: the zip's ``data`` entry
  is JSON (its pickled values are never decoded; only the readable ``_shape`` and ``n`` of the
  spaces and a plain ``policy_kwargs`` are read) and, when present, the ``.json`` file that
  ``baselines/train_ppo.py`` writes beside the checkpoint (with the observation layout);
* the MLP is built here (SB3's ``MlpPolicy`` actor: linear layers with ``tanh`` between them,
  then the action layer; the deterministic action is the arg-max).

Anything else (not a zip, other entries, a custom activation or network class, pickled
objects in the weights, another observation layout or action space) is refused with a
``CheckpointError`` naming the file and what is wrong, on one line. So is an entry that would
inflate beyond ``MAX_WEIGHTS_BYTES`` / ``MAX_JSON_BYTES`` (checked in the zip's directory before
inflating, then read with a cap: a zip bomb costs at most that), JSON nested too deep or with
integers too long to parse, and weights that are not finite real numbers. Needs torch (the
``[train]`` extra).
"""

from __future__ import annotations

import io
import re
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from cellular_ants_env.training.network import (
    MAX_BYTES,
    MAX_JSON_BYTES,
    MAX_WEIGHTS_BYTES,
    CheckpointError,
    PolicyNetwork,
    checked_file,
    layout_in,
    parse_json,
    read_sidecar,
)
from cellular_ants_env.training.recurrent import RecurrentNetwork, is_recurrent_checkpoint, read_recurrent
from cellular_ants_env.training.rllib_checkpoint import is_rllib_checkpoint, read_rllib_checkpoint

#: The actor's weights in an SB3 ``MlpPolicy`` state dict: hidden layer k and the action layer.
HIDDEN = re.compile(r"mlp_extractor\.policy_net\.(\d+)\.(weight|bias)")
ACTION = re.compile(r"action_net\.(weight|bias)")
#: Other weights of an actor-critic MLP policy (the critic), which acting does not need.
CRITIC = re.compile(r"(mlp_extractor\.value_net\.\d+|value_net)\.(weight|bias)")


def read_checkpoint(path: str | Path) -> PolicyNetwork:
    """The actor of an SB3 PPO checkpoint (see the module docstring); never unpickles."""
    import torch

    path, where = checked_file(path)
    try:
        archive = zipfile.ZipFile(path)
    except zipfile.BadZipFile:
        raise CheckpointError(f"{where} is not a zip file (an SB3 checkpoint is one)") from None
    with archive:
        names = set(archive.namelist())
        if "policy.pth" not in names or "data" not in names:
            raise CheckpointError(f"{where} has no 'policy.pth' and 'data' entries (not an SB3 checkpoint)")
        weights_file = read_entry(archive, "policy.pth", MAX_WEIGHTS_BYTES, where)
        data_text = read_entry(archive, "data", MAX_JSON_BYTES, where)
        try:
            state = torch.load(io.BytesIO(weights_file), map_location="cpu", weights_only=True)
        except Exception as err:  # weights_only refuses anything but tensors and plain containers
            first = (str(err).strip().splitlines() or [""])[0]
            raise CheckpointError(
                f"{where}: 'policy.pth' holds more than weights ({type(err).__name__}: {first})"
            ) from None
        data = parse_json(data_text, f"{where}: its 'data' entry")
    if not isinstance(state, dict) or not isinstance(data, dict):
        raise CheckpointError(f"{where}: 'policy.pth' or 'data' is not a mapping")
    _check_policy_kwargs(where, data.get("policy_kwargs"))
    weights = _actor_weights(where, state)
    observation_size = weights[0][0].shape[1]
    n_actions = weights[-1][0].shape[0]
    _check_spaces(where, data, observation_size, n_actions)
    meta = path.with_suffix(".json")
    sidecar = read_sidecar(meta) if meta.is_file() else None
    return PolicyNetwork(
        str(path), weights, observation_size, n_actions, layout_in(sidecar, meta), _masked_in(sidecar, meta)
    )


def read_entry(archive: zipfile.ZipFile, name: str, limit: int, where: str) -> bytes:
    """Entry ``name`` inflated, refused before inflating when the zip's directory says it is
    larger than ``limit`` bytes, and read with a cap of ``limit`` (the directory may lie)."""
    info = archive.getinfo(name)
    if info.file_size > limit:
        raise CheckpointError(
            f"{where}: entry {name!r} inflates to {info.file_size:,} bytes; at most {limit:,} are read"
        )
    try:
        with archive.open(info) as handle:
            content = handle.read(limit + 1)
    except (zipfile.BadZipFile, OSError, EOFError, RuntimeError, NotImplementedError) as err:
        raise CheckpointError(f"{where}: entry {name!r} cannot be read ({type(err).__name__}: {err})") from None
    if len(content) > limit:
        raise CheckpointError(f"{where}: entry {name!r} inflates to more than {limit:,} bytes; at most that is read")
    return content


def _check_policy_kwargs(where: str, kwargs: Any) -> None:
    """Only a plain ``net_arch`` (the default tanh activation, SB3's default MLP); anything
    serialised by pickle would need code to read."""
    if kwargs is None:
        return
    if not isinstance(kwargs, dict) or ":serialized:" in kwargs:
        raise CheckpointError(
            f"{where}: its policy_kwargs are not plain JSON (a custom activation or network class); "
            "only MLP policies with SB3's default tanh activation are loaded"
        )
    unknown = sorted(set(kwargs) - {"net_arch"})
    if unknown:
        raise CheckpointError(f"{where}: policy_kwargs {', '.join(unknown)} are not supported; allowed: net_arch")


def _actor_weights(
    where: str, state: dict[str, Any]
) -> tuple[tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]], ...]:
    import torch

    hidden: dict[int, dict[str, Any]] = {}
    action: dict[str, Any] = {}
    for key, value in state.items():
        if (m := HIDDEN.fullmatch(key)) is not None:
            hidden.setdefault(int(m.group(1)), {})[m.group(2)] = value
        elif (m := ACTION.fullmatch(key)) is not None:
            action[m.group(1)] = value
        elif CRITIC.fullmatch(key) is None:
            raise CheckpointError(f"{where}: weight {key!r} is not part of an MLP actor-critic policy")
    indices = sorted(hidden)
    if not indices or indices != list(range(0, 2 * len(indices), 2)) or set(action) != {"weight", "bias"}:
        raise CheckpointError(f"{where}: its weights are not an MLP actor (hidden layers {indices}, action layer)")
    layers = [(hidden[k].get("weight"), hidden[k].get("bias")) for k in indices] + [(action["weight"], action["bias"])]
    out: list[tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]] = []
    width = None
    for w, b in layers:
        if not isinstance(w, torch.Tensor) or not isinstance(b, torch.Tensor):
            raise CheckpointError(f"{where}: a layer's weight or bias is missing or not a tensor")
        if w.ndim != 2 or b.ndim != 1 or w.shape[0] != b.shape[0]:
            raise CheckpointError(f"{where}: a layer's weight and bias do not fit each other")
        if width is not None and w.shape[1] != width:
            raise CheckpointError(f"{where}: a layer takes {w.shape[1]} inputs after a layer of {width}")
        width = w.shape[0]
        for t in (w, b):
            if not t.is_floating_point():  # complex and integer tensors are not
                raise CheckpointError(f"{where}: a layer's weights are {t.dtype}, not real floating-point numbers")
            if not bool(t.isfinite().all()):
                raise CheckpointError(f"{where}: a layer's weights hold NaN or infinite values")
        out.append((w.detach().numpy().astype(np.float32), b.detach().numpy().astype(np.float32)))
    return tuple(out)


def _check_spaces(where: str, data: dict[str, Any], observation_size: int, n_actions: int) -> None:
    """The spaces' readable fields (never their pickled values) must agree with the weights."""
    obs, act = data.get("observation_space"), data.get("action_space")
    shape = str(obs.get("_shape")).replace(" ", "") if isinstance(obs, dict) and "_shape" in obs else None
    if shape is not None and shape not in (f"[{observation_size}]", f"({observation_size},)"):
        raise CheckpointError(
            f"{where}: its observation space has shape {shape}, its weights read {observation_size} values"
        )
    count = str(act.get("n")) if isinstance(act, dict) and "n" in act else None
    if count is not None and count != str(n_actions):
        raise CheckpointError(f"{where}: its action space has {count} actions, its weights give {n_actions}")


def _masked_in(sidecar: dict[str, Any] | None, meta: Path) -> bool:
    """Whether the ``.json`` beside the checkpoint (``sidecar``, read from ``meta``) says it was
    trained with action masks (``"algorithm"`` in ``MASKED_ALGORITHMS``); ``"ppo"`` or no record: not."""
    if sidecar is None:
        return False
    algorithm = sidecar.get("algorithm", "ppo")
    if not isinstance(algorithm, str) or algorithm not in RECORDED_ALGORITHMS:
        raise CheckpointError(
            f"checkpoint metadata {str(meta)!r}: algorithm must be one of {', '.join(RECORDED_ALGORITHMS)}, "
            f"got {algorithm!r}"
        )
    return algorithm in MASKED_ALGORITHMS


#: What ``baselines/train_ppo.py --algo`` trains.
ALGORITHMS = ("ppo", "maskable_ppo")
#: What ``"algorithm"`` beside a checkpoint may say: those, ``imitation``
#: (``baselines/train_imitation.py``: an MLP actor trained on an expert's moves) and ``mappo``
#: (``baselines/train_mappo.py``: the MLP actor of MAPPO, trained with a critic on the global state).
RECORDED_ALGORITHMS = (*ALGORITHMS, "imitation", "mappo")
#: The algorithms whose policies choose among the moves the robot's masks allow.
MASKED_ALGORITHMS = ("maskable_ppo", "imitation", "mappo")


def read_policy(path: str | Path) -> PolicyNetwork | RecurrentNetwork:
    """The actor of an SB3 checkpoint file, of an RLlib checkpoint directory or of a recurrent
    checkpoint (:mod:`cellular_ants_env.training.recurrent`), read safely."""
    if is_rllib_checkpoint(path):
        return read_rllib_checkpoint(path)
    if is_recurrent_checkpoint(path):
        return read_recurrent(path)
    return read_checkpoint(path)


__all__ = ["ALGORITHMS", "MAX_BYTES", "CheckpointError", "PolicyNetwork", "read_checkpoint", "read_policy"]

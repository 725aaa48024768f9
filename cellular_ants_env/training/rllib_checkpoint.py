"""Read the policy of an RLlib checkpoint directory without running any code from it.

An RLlib checkpoint (``Algorithm.save_to_path(..., use_msgpack=True)``, as
``baselines/train_rllib.py`` writes it) is a directory with ``rllib_checkpoint.json`` at its top.
Its pickled parts (``class_and_ctor_args.pkl`` and friends) are never opened. Read are (with
msgpack's own decoder, not the msgpack-numpy one RLlib patches in, which unpickles object
arrays):

* ``cellular_ants.json`` beside it (plain JSON written by ``train_rllib.py``: the policy id, the
  network's activation and the observation layout); without it the network cannot be known
  without unpickling, so the directory is refused;
* ``learner_group/learner/rl_module/<policy id>/module_state.msgpack``: msgpack, decoded with no
  hooks; each weight is a msgpack-numpy record (dtype, shape, raw bytes) whose dtype must be a
  float type and whose bytes must match its shape; anything else is refused.

RLlib's default PPO module is an MLP encoder (``encoder.encoder`` when the value function shares
it, ``encoder.actor_encoder`` otherwise) with the activation after every layer, then the ``pi``
head's linear layers: the same actor as SB3's ``MlpPolicy``, so the result is a
:class:`~cellular_ants_env.training.network.PolicyNetwork` and acts through the same code.
"""

from __future__ import annotations

import itertools
import re
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from cellular_ants_env.training.network import MAX_BYTES, CheckpointError, PolicyNetwork, read_json_file

#: The file that marks an RLlib checkpoint directory.
MARKER = "rllib_checkpoint.json"
#: Our JSON beside the checkpoint.
SIDECAR = "cellular_ants.json"
ENCODER = re.compile(r"encoder\.(?:encoder|actor_encoder)\.net\.mlp\.(\d+)\.(weight|bias)")
HEAD = re.compile(r"pi\.net\.mlp\.(\d+)\.(weight|bias)")
#: Weights a policy does not need to act (the value function, a clip constant).
IGNORED = re.compile(r"(vf\.|encoder\.critic_encoder\.|pi\.log_std_clip_param_const).*")
FLOAT_TYPES = ("<f4", "<f8", "<f2")


def is_rllib_checkpoint(path: str | Path) -> bool:
    """Whether ``path`` is an RLlib checkpoint directory."""
    path = Path(path)
    return path.is_dir() and (path / MARKER).is_file()


def read_rllib_checkpoint(path: str | Path) -> PolicyNetwork:
    """The actor of the RLlib checkpoint directory ``path`` (see the module docstring)."""
    import msgpack

    unpackb = _plain_unpackb()
    root = Path(path)
    where = f"RLlib checkpoint {str(root)!r}"
    if not is_rllib_checkpoint(root):
        raise CheckpointError(f"{where} is not an RLlib checkpoint directory (no {MARKER})")
    meta = _sidecar(root, where)
    module = root / "learner_group" / "learner" / "rl_module" / meta["policy_id"]
    state_file = module / "module_state.msgpack"
    if not state_file.is_file():
        pickled = (module / "module_state.pkl").is_file()
        raise CheckpointError(
            f"{where}: no module_state.msgpack for policy {meta['policy_id']!r}"
            + (" (its state is pickled: save with use_msgpack=True, as train_rllib.py does)" if pickled else "")
        )
    if state_file.stat().st_size > MAX_BYTES:
        raise CheckpointError(f"{where}: module_state.msgpack is over {MAX_BYTES} bytes")
    try:
        state = unpackb(state_file.read_bytes(), raw=False, strict_map_key=False)
    except (ValueError, msgpack.exceptions.ExtraData) as err:
        raise CheckpointError(f"{where}: module_state.msgpack is not msgpack ({err})") from None
    if not isinstance(state, dict) or not all(isinstance(k, str) for k in state):
        raise CheckpointError(f"{where}: module_state.msgpack is not a mapping of weight names")
    layers = _layers(state, where)
    observation_size, n_actions = layers[0][0].shape[1], layers[-1][0].shape[0]
    return PolicyNetwork(
        path=str(root),
        weights=tuple(layers),
        observation_size=int(observation_size),
        n_actions=int(n_actions),
        layout=tuple((str(n), int(s)) for n, s in meta["observation_layout"]),
    )


def _plain_unpackb() -> Any:
    """msgpack's own ``unpackb``, never a patched one: RLlib patches ``msgpack.unpackb`` with
    msgpack-numpy's, which decodes arrays itself (and object arrays with pickle)."""
    try:
        from msgpack._cmsgpack import unpackb
    except ImportError:  # pragma: no cover - msgpack without its C extension
        from msgpack.fallback import unpackb
    return unpackb


def _sidecar(root: Path, where: str) -> dict[str, Any]:
    file = root / SIDECAR
    if not file.is_file():
        raise CheckpointError(
            f"{where} has no {SIDECAR} (written by baselines/train_rllib.py): its network cannot be known "
            "without unpickling its class, which evaluation never does"
        )
    meta = read_json_file(file, f"{where}: {SIDECAR}")
    if not isinstance(meta, dict) or not isinstance(meta.get("policy_id"), str):
        raise CheckpointError(f"{where}: {SIDECAR} needs a string 'policy_id'")
    if meta.get("activation") != "tanh":
        raise CheckpointError(f"{where}: activation {meta.get('activation')!r}; the loader knows 'tanh'")
    layout = meta.get("observation_layout")
    if not isinstance(layout, list) or not all(
        isinstance(f, list) and len(f) == 2 and isinstance(f[0], str) and isinstance(f[1], int) for f in layout
    ):
        raise CheckpointError(f"{where}: {SIDECAR} needs 'observation_layout' as [[name, size], ...]")
    if not re.fullmatch(r"[A-Za-z0-9_.-]+", meta["policy_id"]):
        raise CheckpointError(f"{where}: policy_id {meta['policy_id']!r} is not a plain name")
    return meta


def _array(name: str, value: Any, where: str) -> npt.NDArray[np.float32]:
    """A msgpack-numpy record as a float32 array, checked; never an object array."""
    if not isinstance(value, dict) or not value.get(b"nd"):
        raise CheckpointError(f"{where}: weight {name!r} is not an array record")
    dtype, shape, data = value.get(b"type"), value.get(b"shape"), value.get(b"data")
    if dtype not in FLOAT_TYPES:
        raise CheckpointError(f"{where}: weight {name!r} has dtype {dtype!r}; allowed: {', '.join(FLOAT_TYPES)}")
    if not isinstance(shape, list) or not all(isinstance(s, int) and s >= 0 for s in shape) or len(shape) > 2:
        raise CheckpointError(f"{where}: weight {name!r} has shape {shape!r}")
    if not isinstance(data, bytes) or len(data) != int(np.prod(shape)) * np.dtype(dtype).itemsize:
        raise CheckpointError(f"{where}: weight {name!r}: its bytes do not match its shape {shape}")
    array = np.frombuffer(data, dtype=np.dtype(dtype)).reshape(shape).astype(np.float32)
    if not np.isfinite(array).all():
        raise CheckpointError(f"{where}: weight {name!r} holds NaN or infinite values")
    return array


def _layers(state: dict[str, Any], where: str) -> list[tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]]:
    encoder: dict[int, dict[str, npt.NDArray[np.float32]]] = {}
    head: dict[int, dict[str, npt.NDArray[np.float32]]] = {}
    for name, value in state.items():
        match = ENCODER.fullmatch(name) or HEAD.fullmatch(name)
        if match is None:
            if IGNORED.fullmatch(name):
                continue
            raise CheckpointError(f"{where}: unexpected weight {name!r} (not RLlib's default PPO MLP module)")
        target = encoder if name.startswith("encoder.") else head
        target.setdefault(int(match.group(1)), {})[match.group(2)] = _array(name, value, where)
    if not encoder or not head:
        raise CheckpointError(f"{where}: no encoder or no pi head among the weights")
    if len(head) != 1:
        raise CheckpointError(f"{where}: the pi head has {len(head)} layers; the loader knows a single linear head")
    layers = []
    for part in (encoder, head):
        for index in sorted(part):
            if set(part[index]) != {"weight", "bias"}:
                raise CheckpointError(f"{where}: layer {index} lacks its weight or bias")
            layers.append((part[index]["weight"], part[index]["bias"]))
    for w, b in layers:
        if w.ndim != 2 or b.shape != (w.shape[0],):
            raise CheckpointError(f"{where}: a layer's weight {w.shape} and bias {b.shape} do not fit")
    for (w, _), (w_next, _) in itertools.pairwise(layers):
        if w_next.shape[1] != w.shape[0]:
            raise CheckpointError(f"{where}: the layers' shapes do not chain ({w.shape} then {w_next.shape})")
    return layers

"""Versioned ids in PettingZoo's registry (PettingZoo >= 1.27), when it has one.

``pettingzoo.make("parallel", "cellular_ants/paper_rect-v4")`` and
``pettingzoo.make("aec", "cellular_ants/paper_rect-v4")`` then build the envs; the plain
factories ``cellular_ants_env.parallel_env`` and ``cellular_ants_env.env`` work without it.
"""

from __future__ import annotations

from cellular_ants_env.scenarios import FAMILIES, PRESETS

NAMESPACE = "cellular_ants"
VERSION = 4
#: Registered ids: one per preset and one per procedural family (a new map every reset).
#: A family whose maps differ in size cannot be one env's scenario (``large``, ``teams``), and an
#: out-of-distribution family has no training maps to draw (``labyrinths``, ``diagonals``): not registered.
ENV_IDS: tuple[str, ...] = tuple(
    f"{NAMESPACE}/{name}-v{VERSION}"
    for name in (*PRESETS, *(n for n, f in FAMILIES.items() if f.fixed_shape and f.trainable))
)


def register_envs() -> bool:
    """Register ``ENV_IDS``; returns False when the installed PettingZoo has no registry."""
    try:
        from pettingzoo import register
        from pettingzoo import spec as find_spec
    except ImportError:
        return False
    for env_id in ENV_IDS:
        scenario = env_id.split("/", 1)[1].rsplit("-v", 1)[0]
        for kind, entry in (("parallel", "parallel_env"), ("aec", "env")):
            try:
                find_spec(kind, env_id)
                continue  # already registered (module reloaded)
            except Exception:
                pass
            register(kind, env_id, entry_point=f"cellular_ants_env.env:{entry}", kwargs={"scenario": scenario})
    return True

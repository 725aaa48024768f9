"""BenchMARL's MAPPO on a cellular-ants task (BenchMARL lives in a virtualenv of its own: see
``.ci/run``; skipped where it is not installed)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("benchmarl")

import torch

from cellular_ants_env.integrations.benchmarl import TASK_SCENARIOS, CellularAntsTask, mappo, short_run


def test_every_preset_and_trainable_family_is_a_task() -> None:
    from cellular_ants_env.scenarios import FAMILIES, PRESETS

    assert set(TASK_SCENARIOS.values()) == set(PRESETS) | {n for n, f in FAMILIES.items() if f.trainable}
    task = CellularAntsTask.TRAPS.get_task({"slot_swaps": False})
    assert task.name == "TRAPS" and task.config == {"slot_swaps": False}
    with pytest.raises(ValueError, match="read no YAML file"):
        CellularAntsTask.TRAPS.get_from_yaml("x.yaml")


def small_run(tmp_path: Path) -> Any:
    """Two iterations of 200 frames from 2 envs, 2 minibatch passes of 100."""
    config = short_run(str(tmp_path), iterations=2, frames_per_batch=200, envs_per_worker=2)
    config.on_policy_n_minibatch_iters = 2
    config.on_policy_minibatch_size = 100
    return config


def test_mappo_trains_a_few_iterations_and_acts_among_allowed_moves(tmp_path: Path) -> None:
    torch.set_num_threads(1)
    task = CellularAntsTask.PAPER_RECT.get_task()
    assert not task.has_state()
    experiment = mappo(task, small_run(tmp_path))
    experiment.run()
    assert experiment.n_iters_performed == 2
    assert experiment.total_frames == 400

    env = task.get_env_fun(1, False, 0, "cpu")()
    with torch.no_grad():
        rollout = env.rollout(max_steps=60, policy=experiment.policy, break_when_any_done=True)
    actions = rollout["robot", "action"]
    masks = rollout["robot", "action_mask"]
    forbidden = (~masks.gather(-1, actions.unsqueeze(-1)).squeeze(-1)).sum()
    assert int(forbidden) == 0  # every move chosen is one its own observation allows


def test_mappo_centralises_its_critic_on_the_global_state(tmp_path: Path) -> None:
    import cellular_ants_env as ca

    torch.set_num_threads(1)
    task = CellularAntsTask.PAPER_RECT.get_task({"state_format": "global"})
    assert task.has_state()
    experiment = mappo(task, small_run(tmp_path))
    experiment.run()
    assert experiment.n_iters_performed == 2
    assert experiment.losses["robot"].critic_network.in_keys == ["state"]  # one critic, on the state
    size = ca.parallel_env("paper_rect", state_format="global").state_space.shape
    assert experiment.test_env.observation_spec["state"].shape[-1:] == size  # (envs, S)


def test_a_wrong_state_format_is_named_when_the_task_is_made() -> None:
    with pytest.raises(ValueError, match=r"state_format must be one of 'codes', 'global'; got 'globl'"):
        CellularAntsTask.PAPER_RECT.get_task({"state_format": "globl"})
    assert not CellularAntsTask.PAPER_RECT.get_task({"state_format": "codes"}).has_state()

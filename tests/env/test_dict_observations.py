"""``observation_format="dict"``: the observation vector and its action mask in one dict, as
PettingZoo's classic envs give them, in the parallel and the AEC form."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium import spaces
from pettingzoo.test import parallel_api_test

import cellular_ants_env as ca
from cellular_ants_env.policies import CARulePolicy


def test_the_dict_holds_the_box_observation_and_the_infos_mask_step_by_step() -> None:
    boxed, keyed = ca.parallel_env("paper_rect"), ca.parallel_env("paper_rect", observation_format="dict")
    space = keyed.observation_space("robot_0")
    assert isinstance(space, spaces.Dict) and set(space.spaces) == {"observation", "action_mask"}
    assert space["observation"] == boxed.observation_space("robot_0")
    assert space["action_mask"] == spaces.Box(0, 1, (9,), dtype=np.int8)
    a, _ = boxed.reset(seed=4)
    b, infos = keyed.reset(seed=4)
    rng = np.random.default_rng(0)
    masked_out = 0
    while boxed.agents:
        assert list(a) == list(b) == boxed.agents == keyed.agents
        for agent in a:
            assert np.array_equal(b[agent]["observation"], a[agent])
            assert np.array_equal(b[agent]["action_mask"], infos[agent]["action_mask"])
            assert b[agent]["action_mask"].dtype == np.int8 and space.contains(b[agent])
        actions = {agent: int(rng.integers(0, 9)) for agent in a}
        masked_out += sum(int(b[agent]["action_mask"][act] == 0) for agent, act in actions.items())
        a, *_ = boxed.step(actions)
        b, _, _, _, infos = keyed.step(actions)
    assert masked_out > 0  # the random moves met masks that forbid some moves: the masks carry information
    assert keyed.episode_metrics() == boxed.episode_metrics()


def test_the_aec_form_observes_dicts_and_the_policies_read_either_format() -> None:
    aec = ca.env("paper_rect", observation_format="dict")
    aec.reset(seed=0)
    first = aec.observe("robot_0")
    assert isinstance(first, dict) and first["action_mask"].shape == (9,)
    keyed, boxed = ca.parallel_env("paper_rect", observation_format="dict"), ca.parallel_env("paper_rect")
    obs_k, _ = keyed.reset(seed=1)
    obs_b, _ = boxed.reset(seed=1)
    for _ in range(30):
        acts_k, acts_b = CARulePolicy(keyed).act(obs_k), CARulePolicy(boxed).act(obs_b)
        assert acts_k == acts_b
        obs_k, *_ = keyed.step(acts_k)
        obs_b, *_ = boxed.step(acts_b)


def test_dict_observations_pass_pettingzoos_parallel_api_test() -> None:
    parallel_api_test(ca.parallel_env("paper_rect", observation_format="dict", max_cycles=30), num_cycles=30)


def test_an_unknown_format_is_refused_and_the_vector_env_keeps_its_arrays() -> None:
    with pytest.raises(ValueError, match=r"observation_format.*'box', 'dict'"):
        ca.parallel_env("paper_rect", observation_format="tuple")
    from cellular_ants_env.training.vec_env import CellularAntsVecEnv

    with pytest.raises(ValueError, match="observation_format: CellularAntsVecEnv gives"):
        CellularAntsVecEnv("paper_rect", n_envs=1, observation_format="dict")

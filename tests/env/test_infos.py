"""Infos: ``infos="fresh"`` (new dicts every step) and ``infos="in_place"`` (one dict per robot,
updated) hold the same values; fresh infos kept by a caller never change; the look-up tables
behind them (cells, agent-keyed dicts) give the same answers on every path."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

import cellular_ants_env as ca
from cellular_ants_env.env.parallel import AgentDicts, CellArrays

_RNG = np.random.default_rng(20261218)
#: small and large teams (the dict and the gather paths of CellArrays), beyond the presets
_SCENARIOS = [
    "paper_rect",
    "mazes/3",
    f"open_{int(_RNG.integers(20, 60))}x{int(_RNG.integers(20, 60))}_r{int(_RNG.integers(48, 120))}",
    f"open_{int(_RNG.integers(10, 40))}x{int(_RNG.integers(10, 40))}_r{int(_RNG.integers(2, 47))}",
]


def _snapshot(infos: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    return {
        a: {k: np.array(v) if isinstance(v, np.ndarray) else v for k, v in info.items()} for a, info in infos.items()
    }


def _same(a: dict[str, dict[str, Any]], b: dict[str, dict[str, Any]]) -> bool:
    return a.keys() == b.keys() and all(
        list(a[k]) == list(b[k]) and all(np.array_equal(a[k][f], b[k][f]) for f in a[k]) for k in a
    )


@pytest.mark.parametrize("scenario", _SCENARIOS)
@pytest.mark.parametrize(("on_arrival", "observation_format"), [("stay", "box"), ("leave", "dict")])
def test_in_place_infos_hold_what_fresh_infos_hold(scenario: str, on_arrival: str, observation_format: str) -> None:
    options = {"on_arrival": on_arrival, "observation_format": observation_format, "max_cycles": 120}
    fresh = ca.parallel_env(scenario, **options)
    shared = ca.parallel_env(scenario, infos="in_place", **options)
    rng = np.random.default_rng(7)
    steps = 0
    for episode in range(2):
        _, a = fresh.reset(seed=episode)
        _, b = shared.reset(seed=episode)
        assert _same(a, b)
        while fresh.agents:
            assert fresh.agents == shared.agents
            actions = dict(zip(fresh.agents, rng.integers(0, 9, len(fresh.agents)).tolist()))
            out_a, out_b = fresh.step(actions), shared.step(actions)
            for x, y in zip(out_a[1:4], out_b[1:4]):
                assert x == y
            assert _same(out_a[4], out_b[4])
            steps += 1
    assert steps > 100


def test_fresh_infos_kept_from_a_step_never_change() -> None:
    env = ca.parallel_env("open_30x30_r60")
    env.reset(seed=1)
    rng = np.random.default_rng(1)
    kept, copies = [], []
    for _ in range(40):
        _, _, _, _, infos = env.step(dict(zip(env.agents, rng.integers(0, 9, len(env.agents)).tolist())))
        kept.append(infos)
        copies.append(_snapshot(infos))
    assert all(_same(k, c) for k, c in zip(kept, copies))
    assert len({id(step["robot_0"]) for step in kept}) == len(kept)


def test_in_place_infos_are_one_dict_per_robot_until_an_event() -> None:
    env = ca.parallel_env("open_30x30_r60", infos="in_place")
    env.reset(seed=1)
    rng = np.random.default_rng(1)
    mine = []
    for _ in range(40):
        _, _, _, _, infos = env.step(dict(zip(env.agents, rng.integers(0, 9, len(env.agents)).tolist())))
        mine.append(infos["robot_5"])
    assert all(info is mine[-1] for info in mine[-10:])  # no release or arrival late in a random walk
    assert mine[-1]["cell"].tolist() == env.simulation.facts(0).robot_rc[5].tolist()
    _, again = env.reset(seed=2)
    assert again["robot_5"] is not mine[-1]  # a reset hands out new dicts


def test_in_place_env_passes_pettingzoo_parallel_api_test() -> None:
    parallel_api_test(ca.parallel_env("paper_rect", infos="in_place"), num_cycles=200)


def test_infos_mode_is_checked_by_name() -> None:
    with pytest.raises(ValueError, match=r"infos must be one of 'fresh', 'in_place'; got 'shared'"):
        ca.parallel_env("paper_rect", infos="shared")


@pytest.mark.parametrize(("height", "width"), [(5, 7), (31, 25), (130, 3)])
def test_cell_arrays_give_row_and_column_on_both_paths(height: int, width: int) -> None:
    cells = CellArrays(height, width)
    rng = np.random.default_rng(height * width)
    n_cells = (height + 2) * (width + 2)
    for size in (1, CellArrays.GATHER_FROM - 1, CellArrays.GATHER_FROM, 500):
        flat = rng.integers(0, n_cells, size)
        arrays = cells.of(flat)
        expected = np.stack(np.divmod(flat, width + 2), axis=1) - 1
        assert np.array_equal(np.array(arrays).reshape(-1, 2), expected)
        assert all(a.dtype == np.int64 and not a.flags.writeable for a in arrays)
        again = cells.of(flat[::-1])  # the same shared array for a cell, whichever path asks
        assert all(x is y for x, y in zip(arrays, again[::-1]))
    small, large = cells.of(np.array([3])), cells.of(np.full(CellArrays.GATHER_FROM, 3))
    assert small[0] is large[0]


def test_agent_dicts_are_new_on_every_call() -> None:
    agents = [f"robot_{i}" for i in range(5)]
    keyed = AgentDicts(agents)
    first = keyed.filled(False)
    first["robot_0"] = "written"
    del first["robot_1"]
    assert keyed.filled(False) == dict.fromkeys(agents, False)
    assert keyed.filled(True) == dict.fromkeys(agents, True)
    zipped = keyed.zipped(range(5))
    assert list(zipped.items()) == [(a, i) for i, a in enumerate(agents)]
    zipped["robot_4"] = -1
    zipped["extra"] = 1
    del zipped["robot_0"]
    assert list(keyed.zipped(range(5)).items()) == [(a, i) for i, a in enumerate(agents)]


@pytest.mark.parametrize("scenario", ["paper_rect", "open_40x40_r100"])  # Python's bounds, numpy's
@pytest.mark.parametrize(
    ("value", "message"),
    [
        (9, r"actions\['robot_3'\] must be an integer in 0..8"),
        (-1, r"actions\['robot_3'\] must be an integer in 0..8"),
        (2**63, r"actions\['robot_3'\] must be an integer in 0..8 .*got 9223372036854775808"),
        (-(2**64), r"actions\['robot_3'\] must be an integer in 0..8"),
        (True, r"actions\['robot_3'\].*got True"),
        (np.uint64(9), r"actions\['robot_3'\].*got np.uint64\(9\)"),
        (np.int16(-1), r"actions\['robot_3'\].*got np.int16\(-1\)"),
        (np.float64(1.0), r"actions\['robot_3'\].*float64"),
    ],
)
@pytest.mark.parametrize("others", [0, np.int64(0)])  # among Python ints or numpy integers
def test_bad_actions_are_named_for_small_and_large_teams(scenario: str, value: Any, message: str, others: Any) -> None:
    env = ca.parallel_env(scenario)
    env.reset(seed=0)
    actions: dict[str, Any] = dict.fromkeys(env.agents, others)
    actions["robot_3"] = value
    with pytest.raises(ValueError, match=message):
        env.step(actions)


@pytest.mark.parametrize("scenario", ["paper_rect", "open_40x40_r100"])
def test_mixed_integer_types_are_actions_for_small_and_large_teams(scenario: str) -> None:
    kinds = [int, np.int64, np.uint64, np.int8, np.uint16, np.int32]
    plain, mixed = ca.parallel_env(scenario), ca.parallel_env(scenario)
    plain.reset(seed=0)
    mixed.reset(seed=0)
    rng = np.random.default_rng(3)
    for _ in range(5):
        moves = rng.integers(0, 9, len(plain.agents)).tolist()
        a = plain.step(dict(zip(plain.agents, moves)))
        b = mixed.step({agent: kinds[i % len(kinds)](m) for i, (agent, m) in enumerate(zip(mixed.agents, moves))})
        assert a[1] == b[1] and all(np.array_equal(a[0][k], b[0][k]) for k in a[0])

"""The size-free fields of env v3: golden values by hand, bounds on any map, both kernels."""

from __future__ import annotations

import numpy as np
import pytest

import cellular_ants_env as ca
from cellular_ants_env.layout import FIELD_SIZES, V2_FIELDS, ObservationLayout

from ..conftest import ascii_env


@pytest.mark.parametrize("kernels", ["numpy", "numba"])
def test_golden_values_by_hand(kernels: str) -> None:
    # robot_0 at (0, 0), its nest 3 rows down and 4 columns right; robot_1 six columns right of it
    env = ascii_env(
        """
        S.....S
        .......
        .......
        ....N.N
        """,
        n_groups=1,
        kernels=kernels,
    )
    obs, _ = env.reset(seed=0)
    layout = env.layout
    o = obs["robot_0"]
    assert layout.get(o, "to_nest").tolist() == [3.0, 4.0]
    assert layout.get(o, "nest_dir").tolist() == pytest.approx([0.6, 0.8])  # (3, 4) / 5
    assert layout.get(o, "nest_near")[0] == pytest.approx(8 / (8 + 4))  # Chebyshev distance 4
    assert layout.get(o, "right").tolist() == [0.0, 6.0]
    assert layout.get(o, "right_near").tolist() == [0.0, 1.0]  # 6 cells clipped to 4, over 4
    assert layout.get(o, "left_near").tolist() == [0.0, 0.0]  # no left neighbour
    mate = obs["robot_1"]
    assert layout.get(mate, "left_near").tolist() == [0.0, -1.0]
    assert layout.get(mate, "nest_dir").tolist() == [1.0, 0.0]  # straight down, 3 rows
    # on the nest: no direction, nearness 1
    obs, *_ = env.step({"robot_0": 0, "robot_1": 5})
    obs, *_ = env.step({"robot_0": 0, "robot_1": 5})
    obs, *_ = env.step({"robot_0": 0, "robot_1": 5})
    assert layout.get(obs["robot_1"], "nest_dir").tolist() == [0.0, 0.0]
    assert layout.get(obs["robot_1"], "nest_near")[0] == 1.0


def test_they_stay_bounded_on_a_large_map_where_the_offsets_do_not() -> None:
    env = ca.parallel_env("large/1000000")
    obs, _ = env.reset(seed=0)
    stacked = np.stack(list(obs.values()))
    layout = env.layout
    assert np.abs(layout.get(stacked, "to_nest")).max() > 20  # the raw offsets grow with the map
    for name in ("nest_dir", "nest_near", "left_near", "right_near"):
        values = layout.get(stacked, name)
        assert np.abs(values).max() <= 1.0, name
    low, high = layout.bounds()
    assert np.all(stacked >= low) and np.all(stacked <= high)


def test_the_first_51_values_are_v2s_and_columns_pick_fields_by_name() -> None:
    layout = ObservationLayout(21, 25, 10, 5)
    assert sum(k for _, k in V2_FIELDS) == 51 and layout.size == 58
    assert layout.columns(V2_FIELDS).tolist() == list(range(51))
    picked = layout.columns((("nest_near", 1), ("heading", 2)))
    assert picked.tolist() == [layout.slices["nest_near"].start, 36, 37]
    with pytest.raises(ValueError, match="'to_goal' of size 2 is not in this layout"):
        layout.columns((("to_goal", 2),))
    with pytest.raises(ValueError, match="'heading' of size 3"):
        layout.columns((("heading", 3),))
    assert [n for n, _ in FIELD_SIZES[-4:]] == ["nest_dir", "nest_near", "left_near", "right_near"]

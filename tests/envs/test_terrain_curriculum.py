"""Tests of the game-inspired terrain curriculum (promote / demote / clamp / wrap) and its helpers."""

from __future__ import annotations

import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from dwqpp.envs.terrain_curriculum import (
    assign_columns,
    initial_levels,
    level_moves,
    levels_by_kind,
    spawn_origins,
    update_levels,
)


def test_update_levels_hand_cases() -> None:
    # tile 8 m -> promote when distance > 4 m; demote when distance < 0.5 * command distance.
    levels = torch.tensor([3, 3, 3, 0, 3, 3])
    distance = torch.tensor([4.5, 1.0, 3.0, 0.0, 4.5, 4.0])
    command = torch.tensor([20.0, 20.0, 4.0, 20.0, 20.0, 4.0])
    # row 0: 4.5 > 4 -> +1 (even though 4.5 < 0.5*20: promotion wins)
    # row 1: 1.0 < 10 -> -1;  row 2: 3.0 >= 2 and <= 4 -> stays;  row 3: 0 < 10 -> -1, clamped at 0
    # row 4: same as row 0;  row 5: 4.0 is not > 4 and not < 2 -> stays
    new = update_levels(levels, distance, command, 8.0, 10, generator=torch.Generator().manual_seed(0))
    assert new.tolist() == [4, 2, 3, 0, 4, 3] and new.dtype == torch.int64


def test_level_moves_hand_case_matches_update_levels() -> None:
    # the same rows as above: promoted 0 and 4, demoted 1 and 3 (row 3 at level 0 too), rows 2 and 5 stay
    distance = torch.tensor([4.5, 1.0, 3.0, 0.0, 4.5, 4.0])
    command = torch.tensor([20.0, 20.0, 4.0, 20.0, 20.0, 4.0])
    promote, demote = level_moves(distance, command, 8.0)
    assert promote.tolist() == [True, False, False, False, True, False]
    assert demote.tolist() == [False, True, False, True, False, False]
    assert not bool((promote & demote).any())


def test_robots_passing_the_top_level_go_to_a_random_level() -> None:
    n = 2000
    levels, walked, asked = torch.full((n,), 9), torch.full((n,), 5.0), torch.zeros(n)
    new = update_levels(levels, walked, asked, 8.0, 10, generator=torch.Generator().manual_seed(1))
    assert new.min() >= 0 and new.max() <= 9
    assert len(new.unique()) == 10  # spread over all levels, not clamped at the top
    again = update_levels(levels, walked, asked, 8.0, 10, generator=torch.Generator().manual_seed(1))
    assert torch.equal(new, again)  # randomness comes from the injected generator only


@settings(max_examples=30, deadline=None)
@given(n=st.integers(1, 64), num_levels=st.integers(1, 12), seed=st.integers(0, 1000))
def test_update_levels_stays_in_range_and_moves_by_at_most_one(n: int, num_levels: int, seed: int) -> None:
    gen = torch.Generator().manual_seed(seed)
    levels = torch.randint(0, num_levels, (n,), generator=gen)
    distance, command = 10.0 * torch.rand(n, generator=gen), 20.0 * torch.rand(n, generator=gen)
    new = update_levels(levels, distance, command, 8.0, num_levels, generator=gen)
    assert new.shape == (n,) and (new >= 0).all() and (new < num_levels).all()
    wrapped = (levels == num_levels - 1) & (distance > 4.0)
    assert ((new - levels).abs()[~wrapped] <= 1).all()


def test_columns_spawn_and_initial_levels() -> None:
    cols = assign_columns(10, 4)
    assert cols.tolist() == [0, 1, 2, 3, 0, 1, 2, 3, 0, 1]                       # the env's round-robin rule
    counts = torch.bincount(assign_columns(1000, 16), minlength=16)
    assert counts.max() - counts.min() <= 1
    init = initial_levels(500, 4, 10, generator=torch.Generator().manual_seed(0))
    assert init.min() == 0 and init.max() == 4
    assert initial_levels(50, 20, 3, generator=torch.Generator()).max() <= 2
    origins = torch.arange(2 * 3 * 3, dtype=torch.float32).reshape(2, 3, 3)  # [L, C_tiles, 3]
    out = spawn_origins(origins, torch.tensor([1, 0]), torch.tensor([2, 1]))
    assert torch.equal(out, torch.stack([origins[1, 2], origins[0, 1]]))
    with pytest.raises(ValueError, match="max_init_level"):
        initial_levels(5, -1, 10, generator=torch.Generator())


def test_levels_by_kind_hand_case() -> None:
    """Four columns (flat, stairs_up, stairs_up, gap), five robots; the gap column has no robot."""
    levels = torch.tensor([1, 4, 2, 0, 3])
    cols = torch.tensor([0, 1, 2, 0, 1])
    out = levels_by_kind(levels, cols, ("flat", "stairs_up", "stairs_up", "gap"))
    assert out["flat"] == 0.5 and out["stairs_up"] == 3.0 and math.isnan(out["gap"]) and len(out) == 3

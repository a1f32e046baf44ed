"""Per-robot terrain box slots: the selection covers the window, and the simulation really has those boxes."""

from __future__ import annotations

import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from dwqpp.envs.box_slots import PARK_DEPTH, BoxSlotCfg, build_box_grid, select_boxes


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 1000), n=st.integers(1, 5), m=st.integers(0, 60), k=st.integers(1, 80))
def test_selection_keeps_every_near_box_or_reports_overflow(seed: int, n: int, m: int, k: int) -> None:
    g = torch.Generator().manual_seed(seed)
    boxes = torch.cat([torch.rand(m, 3, generator=g) * 20, 0.05 + torch.rand(m, 3, generator=g)], -1)   # [M, 6]
    xy = torch.rand(n, 2, generator=g) * 20
    centres, halfs, count = select_boxes(boxes, xy, window=3.0, slots=k)
    assert centres.shape == (n, k, 3) and halfs.shape == (n, k, 3)
    gap = ((xy[:, None] - boxes[None, :, :2]).abs() - boxes[None, :, 3:5]).clamp(min=0).amax(-1)   # [n, M]
    for i in range(n):
        near = boxes[gap[i] <= 3.0]
        assert int(count[i]) == near.shape[0]
        chosen = {tuple(c.tolist()) for c, h in zip(centres[i], halfs[i], strict=True) if c[2] > PARK_DEPTH}
        if near.shape[0] <= k:                      # all of them are there
            assert chosen == {tuple(b[:3].tolist()) for b in near}
        else:                                       # the k nearest are there
            assert len(chosen) == k
    parked = centres[..., 2] == PARK_DEPTH
    assert (halfs[parked] == 0.01).all()


def test_cfg_validation_names_the_field() -> None:
    import pytest

    with pytest.raises(ValueError, match="refresh"):
        BoxSlotCfg(window=2.0, refresh=2.5)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 1000), n=st.integers(1, 40), m=st.integers(0, 80), k=st.integers(1, 40),
       window=st.floats(0.3, 3.0), pitch=st.floats(0.2, 2.0))
def test_grid_selection_matches_the_full_scan(seed: int, n: int, m: int, k: int, window: float, pitch: float) -> None:
    """The bucketed selection chooses the same boxes as the scan over all M, also for points off the lattice."""
    g = torch.Generator().manual_seed(seed)
    boxes = torch.cat([torch.rand(m, 3, generator=g) * 12, 0.05 + 1.5 * torch.rand(m, 3, generator=g)], -1)
    xy = torch.rand(n, 2, generator=g) * 20 - 4                      # some points beyond every box
    grid = build_box_grid(boxes, window, pitch)
    c_ref, h_ref, n_ref = select_boxes(boxes, xy, window, k)
    c_grid, h_grid, n_grid = select_boxes(boxes, xy, window, k, grid=grid)
    assert torch.equal(n_ref, n_grid)
    gap = lambda c, h: ((xy[:, None] - c[..., :2]).abs() - h[..., :2]).clamp(min=0).amax(-1)  # noqa: E731
    for i in range(n):
        if int(n_ref[i]) <= k:                      # every box of the window, as a set
            ref = sorted(tuple(r) for r in torch.cat((c_ref[i], h_ref[i]), -1).tolist())
            got = sorted(tuple(r) for r in torch.cat((c_grid[i], h_grid[i]), -1).tolist())
            assert ref == got
        else:                                       # k boxes at the same distances
            assert torch.equal(gap(c_ref, h_ref)[i].sort().values, gap(c_grid, h_grid)[i].sort().values)


def test_grid_refuses_a_larger_window() -> None:
    import pytest

    boxes = torch.tensor([[0.0, 0.0, 0.1, 0.5, 0.5, 0.1]])
    with pytest.raises(ValueError, match="window"):
        select_boxes(boxes, torch.zeros(1, 2), 2.0, 4, grid=build_box_grid(boxes, 1.0))


def test_default_window_never_overflows_the_training_and_evaluation_terrain() -> None:
    """Every window of the default training grid and of the evaluation tiles holds at most ``slots`` boxes: an
    overflow drops boxes that a robot walking on may reach (1.5 m windows held up to 41 on stair tiles)."""
    import numpy as np

    from dwqpp.envs.terrain import TerrainCfg, generate_terrain, single_tile_terrain
    from dwqpp.evaluation import scenarios as S

    cfg = BoxSlotCfg()
    g = torch.Generator().manual_seed(0)
    terrains = [generate_terrain(TerrainCfg(), rng=np.random.default_rng(0))]
    for sc in (S.linear_stairs(0.05), S.linear_stairs(0.30, 0.6), S.stairs_easy(), S.discrete()):
        terrains.append(single_tile_terrain(sc.tile, cfg=TerrainCfg(num_levels=1, num_cols=1, tile_size=sc.tile_size),
                                            rng=np.random.default_rng(0)))
    for t in terrains:
        boxes = torch.tensor(t.boxes, dtype=torch.float32)
        lo, hi = boxes[:, :2].min(0).values, boxes[:, :2].max(0).values
        xy = lo + torch.rand(20000, 2, generator=g) * (hi - lo)
        _, _, count = select_boxes(boxes, xy, cfg.window, cfg.slots, grid=build_box_grid(boxes, cfg.window))
        assert int(count.max()) <= cfg.slots

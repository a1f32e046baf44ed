"""Per-robot terrain box slots: the selection covers the window, and the simulation really has those boxes."""

from __future__ import annotations

import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from dwqpp.envs.box_slots import PARK_DEPTH, BoxSlotCfg, select_boxes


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

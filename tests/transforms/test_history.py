"""Tests of dwqpp.transforms.history (proprioceptive history o^{p,H}_t)."""

from __future__ import annotations

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from dwqpp.envs import layout
from dwqpp.transforms.history import HistoryCfg, ProprioHistory, push_history, refill_history
from tests.contract import TransformContract, make_env, run


@settings(max_examples=20, deadline=None)
@given(n=st.integers(1, 8), h=st.integers(1, 6), d=st.integers(1, 5))
def test_push_newest_last_and_refill(n: int, h: int, d: int) -> None:
    hist, o_t, rows = torch.randn(n, h, d), torch.randn(n, d), torch.arange(n) % 2 == 0
    out = push_history(hist, o_t)
    assert out.shape == (n, h, d) and torch.equal(out[:, -1], o_t)
    assert torch.equal(out[:, :-1], hist[:, 1:])
    re = refill_history(hist, o_t, rows)
    assert torch.equal(re[rows], o_t[rows, None].expand(-1, h, -1)) and torch.equal(re[~rows], hist[~rows])


def test_cfg_validation_names_the_field() -> None:
    with pytest.raises(ValueError, match="length"):
        HistoryCfg(length=0)


def test_history_in_env_is_the_last_h_observations() -> None:
    tds = run(make_env(ProprioHistory(), max_steps=10**6), 7)
    hist = tds[-1].get("proprio_history")                                   # [N, 5, 45]
    want = torch.stack([td.get(layout.PROPRIO) for td in tds[-5:]], dim=1)
    assert torch.equal(hist, want)


def test_reset_rows_are_filled_with_the_current_observation() -> None:
    env = make_env(ProprioHistory(), max_steps=10**6)
    td = env.reset()
    assert torch.equal(td.get("proprio_history"), td.get(layout.PROPRIO)[:, None].expand(-1, 5, -1))


class TestHistoryContract(TransformContract):
    randomizer = False

    def make_transform(self, generator: torch.Generator) -> ProprioHistory:
        return ProprioHistory()

"""Tests of dwqpp.transforms.roll_drop (observation dropout during rollouts, Campanaro et al. 2023)."""

from __future__ import annotations

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from dwqpp.envs import layout
from dwqpp.transforms.roll_drop import RollDrop, RollDropCfg, roll_drop
from tests.contract import TransformContract, make_env, run


@settings(max_examples=15, deadline=None)
@given(rate=st.floats(0.0, 0.9), seed=st.integers(0, 2**16))
def test_kept_elements_are_rescaled_and_dropped_are_zero(rate: float, seed: int) -> None:
    x = torch.rand(8, 45) + 0.5
    out = roll_drop(x, rate, rescale=True, generator=torch.Generator().manual_seed(seed))
    kept = out != 0
    torch.testing.assert_close(out[kept], x[kept] / (1 - rate))
    raw = roll_drop(x, rate, rescale=False, generator=torch.Generator().manual_seed(seed))
    assert torch.equal(raw != 0, kept) and torch.equal(raw[kept], x[kept])


def test_drop_rate_and_unbiasedness() -> None:
    x = torch.ones(4000, 45)
    out = roll_drop(x, 0.2, rescale=True, generator=torch.Generator().manual_seed(0))
    assert abs((out == 0).double().mean().item() - 0.2) < 0.005 and abs(out.mean().item() - 1.0) < 0.01


def test_cfg_validation_names_the_field() -> None:
    with pytest.raises(ValueError, match="rate"):
        RollDropCfg(rate=1.0)


def test_rate_zero_is_the_identity() -> None:
    got = run(make_env(RollDrop(RollDropCfg(rate=0.0), generator=torch.Generator())), 4)
    want = run(make_env(None), 4)
    assert all(torch.equal(a.get(layout.PROPRIO), b.get(layout.PROPRIO)) for a, b in zip(got, want, strict=True))


class TestRollDropContract(TransformContract):
    def make_transform(self, generator: torch.Generator) -> RollDrop:
        return RollDrop(RollDropCfg(rate=0.1), generator=generator)

    def test_partial_reset_leaves_other_rows(self) -> None:
        pytest.skip("stateless: fresh dropout mask every step, no per-robot state")

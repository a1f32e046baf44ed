from __future__ import annotations

import itertools
import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from dwqpp.objectives.adaboot import AdaBoot, AdaBootCfg, adaboot_probability, sample_boot_mask


def test_adaboot_hand_computed() -> None:
    # R = (1, 3): mean 2, sample std sqrt(((1-2)^2 + (3-2)^2) / 1) = sqrt(2), CV = sqrt(2)/2 = 0.70711,
    # tanh(0.70711) = (e^1.41421 - 1) / (e^1.41421 + 1) = 3.11325 / 5.11325 = 0.60886 -> p_boot = 0.39114
    p = adaboot_probability(torch.tensor([1.0, 3.0]))
    assert p.shape == () and math.isclose(p.item(), 1.0 - math.tanh(math.sqrt(2.0) / 2.0), rel_tol=1e-6)
    assert math.isclose(p.item(), 0.39114, abs_tol=1e-5)


def test_adaboot_degenerate_inputs_fall_back_to_zero() -> None:
    assert adaboot_probability(torch.tensor([])).item() == 0.0  # m = 0
    assert adaboot_probability(torch.tensor([4.0])).item() == 0.0  # m = 1: no spread
    assert adaboot_probability(torch.tensor([-1.0, 1.0])).item() == 0.0  # mean 0, CV undefined
    assert adaboot_probability(torch.zeros(8)).item() == 0.0  # 0 / 0
    # non-finite entries are ignored: same as R = (1, 3)
    both = adaboot_probability(torch.tensor([1.0, float("nan"), 3.0, float("inf")]))
    torch.testing.assert_close(both, adaboot_probability(torch.tensor([1.0, 3.0])))
    assert adaboot_probability(torch.full((5,), 2.5)).item() == 1.0  # identical returns: CV = 0


@settings(max_examples=40, deadline=None)
@given(r=st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=0, max_size=20))
def test_adaboot_in_unit_interval(r: list[float]) -> None:
    p = adaboot_probability(torch.tensor(r, dtype=torch.float64))
    assert 0.0 <= p.item() <= 1.0


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**16), scale=st.floats(-100.0, 100.0).filter(lambda c: abs(c) > 1e-2))
def test_adaboot_is_scale_invariant(seed: int, scale: float) -> None:
    r = 5.0 + torch.randn(16, generator=torch.Generator().manual_seed(seed), dtype=torch.float64)
    torch.testing.assert_close(adaboot_probability(scale * r), adaboot_probability(r))


def test_adaboot_rises_as_cv_falls() -> None:
    base = torch.randn(64, generator=torch.Generator().manual_seed(0))
    spreads = (4.0, 2.0, 1.0, 0.5, 0.1, 0.0)  # CV = spread * std(base) / 10 falls
    p = [adaboot_probability(10.0 + s * base).item() for s in spreads]
    assert all(a < b for a, b in itertools.pairwise(p)) and p[-1] == 1.0


def test_sample_boot_mask_rate_extremes_and_reproducibility() -> None:
    m = sample_boot_mask(0.3, 20_000, generator=torch.Generator().manual_seed(1))
    assert m.dtype == torch.bool and m.shape == (20_000,)
    assert abs(m.float().mean().item() - 0.3) < 0.02  # 3 sigma = 3 * sqrt(0.21 / 2e4) = 0.0097
    assert not sample_boot_mask(0.0, 100, generator=torch.Generator()).any()
    assert sample_boot_mask(torch.tensor(1.0), 100, generator=torch.Generator()).all()
    a = sample_boot_mask(0.5, 50, generator=torch.Generator().manual_seed(7))
    b = sample_boot_mask(0.5, 50, generator=torch.Generator().manual_seed(7))
    assert torch.equal(a, b)


def test_adaboot_module_state_dict_resume() -> None:
    ada = AdaBoot()
    assert ada.p_boot.item() == 0.0  # p_init: ground truth until the first update
    p = ada.update(torch.tensor([1.0, 3.0]))
    resumed = AdaBoot()
    resumed.load_state_dict(ada.state_dict())
    assert resumed.p_boot.item() == pytest.approx(p.item())
    assert resumed.sample(10, generator=torch.Generator().manual_seed(0)).shape == (10,)
    with pytest.raises(ValueError, match="p_init"):
        AdaBootCfg(p_init=1.5)

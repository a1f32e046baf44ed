from __future__ import annotations

import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from dwqpp.objectives.adaptive_beta import AdaptiveBeta, AdaptiveBetaCfg, adapt_beta, proprio_beta_cfg


def test_adapt_beta_hand_computed() -> None:
    kw = {"delta": 1.0, "tau": 0.1, "beta_min": 0.1, "beta_max": 10.0}
    # L = 0 < tau: k = exp(1 * (0.1 - 0)) = 1.10517 -> beta = 5 * 1.10517 = 5.52585
    assert adapt_beta(torch.tensor(5.0), torch.tensor(0.0), **kw).item() == pytest.approx(5.0 * math.exp(0.1))
    # L = 2.1 > tau: k = exp(-2) = 0.13534 -> beta = 0.67668
    assert adapt_beta(torch.tensor(5.0), torch.tensor(2.1), **kw).item() == pytest.approx(5.0 * math.exp(-2.0))
    # L = 10.1: k = exp(-10) -> 5 * 4.54e-5 < beta_min -> clipped to 0.1
    assert adapt_beta(torch.tensor(5.0), torch.tensor(10.1), **kw).item() == pytest.approx(0.1)
    # L = tau: k = 1 -> unchanged
    assert adapt_beta(torch.tensor(5.0), torch.tensor(0.1), **kw).item() == pytest.approx(5.0)


@settings(max_examples=50, deadline=None)
@given(
    beta=st.floats(0.1, 10.0),
    recon=st.floats(0.0, 1.0),
    tau=st.floats(0.0, 1.0),
    delta=st.floats(1e-3, 100.0),
)
def test_adapt_beta_direction_and_bounds(beta: float, recon: float, tau: float, delta: float) -> None:
    new = adapt_beta(torch.tensor(beta), torch.tensor(recon), delta=delta, tau=tau, beta_min=0.1, beta_max=10.0)
    assert 0.1 - 1e-6 <= new.item() <= 10.0 + 1e-5
    if recon > tau:
        assert new.item() <= beta * (1 + 1e-6)  # error above tau: beta moves down
    elif recon < tau:
        assert new.item() >= beta * (1 - 1e-6)  # below: up


def test_scheduler_moves_down_then_up_within_bounds() -> None:
    cfg = AdaptiveBetaCfg()  # tau = 2.5e-3, delta = 20, [0.1, 10], beta_0 = 5
    sched = AdaptiveBeta(cfg)
    trace = [sched.step(0.05).item() for _ in range(20)]  # L = 20 tau: k = exp(-0.95) per step
    assert all(b <= a for a, b in zip([5.0, *trace], trace, strict=False)) and trace[-1] == pytest.approx(0.1)
    trace = [sched.step(0.0).item() for _ in range(200)]  # L = 0: k = exp(0.05) per step
    assert all(b >= a for a, b in zip([0.1, *trace], trace, strict=False)) and trace[-1] == pytest.approx(10.0)
    assert trace[0] == pytest.approx(0.1 * math.exp(0.05))  # at most 5 % per iteration upwards


def test_scheduler_fixed_beta_and_state_dict_resume() -> None:
    fixed = AdaptiveBeta(proprio_beta_cfg())
    assert fixed.step(100.0).item() == 5.0  # paper: beta = 5 for L^p, not scheduled by default
    sched = AdaptiveBeta()
    for _ in range(3):
        sched.step(0.1)
    resumed = AdaptiveBeta()
    resumed.load_state_dict(sched.state_dict())
    assert resumed.beta.item() == sched.beta.item() != 5.0
    assert resumed.step(0.0).item() == pytest.approx(sched.step(0.0).item())


def test_cfg_validation_names_the_field() -> None:
    with pytest.raises(ValueError, match="delta"):
        AdaptiveBetaCfg(delta=0.0)
    with pytest.raises(ValueError, match="beta_init"):
        AdaptiveBetaCfg(beta_init=20.0)

"""Tests of dwqpp/modules/reparam.py (DreamWaQ++ Eq. 5)."""

from __future__ import annotations

import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from dwqpp.modules.reparam import GaussianHead, constrained_reparameterize, sample_eps


@settings(max_examples=30, deadline=None)
@given(
    n=st.integers(1, 6),
    z=st.integers(1, 5),
    log_scale=st.floats(-3, 8),
    seed=st.integers(0, 2**16),
)
def test_constrained_reparameterize_clamps_sigma(n: int, z: int, log_scale: float, seed: int) -> None:
    g = torch.Generator().manual_seed(seed)
    mu, eps = torch.randn(n, z, generator=g), torch.randn(n, z, generator=g)
    sigma = torch.randn(n, z, generator=g) * 10.0**log_scale  # negative and huge sigmas included
    out = constrained_reparameterize(mu, sigma, eps)
    # z = mu + min(max(sigma, 0), 5) * eps, elementwise
    expected = mu + torch.tensor([[min(max(s, 0.0), 5.0) for s in row] for row in sigma.tolist()]) * eps
    torch.testing.assert_close(out, expected)


def test_constrained_reparameterize_infinite_sigma_is_bounded() -> None:
    mu, eps = torch.zeros(1, 2), torch.ones(1, 2)
    out = constrained_reparameterize(mu, torch.tensor([[math.inf, -math.inf]]), eps)
    assert out.tolist() == [[5.0, 0.0]]


@pytest.mark.parametrize("scale", [1e6, -1e6])
def test_gaussian_head_bounds_and_finite_grads_under_extreme_inputs(scale: float) -> None:
    torch.manual_seed(0)
    head = GaussianHead(8, 4)
    x = torch.full((16, 8), scale) * torch.randn(16, 8).sign()
    z, _mu, sigma = head(x, eps=torch.randn(16, 4))
    assert ((sigma >= 0.0) & (sigma <= 5.0)).all() and torch.isfinite(z).all() and torch.isfinite(sigma).all()
    assert (sigma == 5.0).any() and (sigma < 1e-3).any()  # both bounds reached
    (z.sum() + sigma.sum()).backward()
    assert all(torch.isfinite(p.grad).all() for p in head.parameters())


def test_gaussian_head_eps_reproduces_z_and_deterministic_is_mu() -> None:
    torch.manual_seed(0)
    head = GaussianHead(6, 3, sigma_min=0.1, sigma_max=2.0)
    x = torch.randn(5, 6)
    eps = sample_eps(x, 3, generator=torch.Generator().manual_seed(1))
    z1, mu, sigma = head(x, eps=eps)
    z2, _, _ = head(x, eps=eps.clone())
    assert torch.equal(z1, z2)
    torch.testing.assert_close(z1, mu + sigma * eps)
    assert ((sigma >= 0.1) & (sigma <= 2.0)).all()
    zd, mud, _ = head(x, deterministic=True)
    assert torch.equal(zd, mud) and torch.equal(mud, mu)
    assert torch.equal(sample_eps(x, 3, deterministic=True), torch.zeros(5, 3))


def test_gaussian_head_rejects_bad_bounds() -> None:
    with pytest.raises(ValueError, match="sigma_min"):
        GaussianHead(2, 2, sigma_min=3.0, sigma_max=1.0)

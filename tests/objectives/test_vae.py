from __future__ import annotations

import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from tensordict import TensorDict
from torch import nn

from dwqpp.objectives.vae import (
    BetaVAELoss,
    BetaVAELossCfg,
    beta_vae_loss,
    first_linear_weight_norm,
    gaussian_kl,
)


def test_gaussian_kl_hand_computed() -> None:
    mu = torch.tensor([[1.0, 0.0, 0.0]])
    sigma = torch.tensor([[1.0, math.e, 0.0]])
    # dim 0: 0.5 (1 + 1 - 1) - log 1 = 0.5
    # dim 1: 0.5 (e^2 + 0 - 1) - log e = 0.5 * 6.389056 - 1 = 2.194528
    # dim 2: sigma = 0 is clamped to 1e-6 in the log: 0.5 (0 + 0 - 1) - log 1e-6 = -0.5 + 13.815511 = 13.315511
    torch.testing.assert_close(gaussian_kl(mu, sigma), torch.tensor([[0.5, 2.194528, 13.315511]]))


def test_beta_vae_loss_hand_computed() -> None:
    x_hat, x = torch.tensor([[1.0, 1.0]]), torch.tensor([[0.0, 0.0]])
    mu, sigma = torch.tensor([[1.0, 0.0]]), torch.tensor([[1.0, 1.0]])
    # recon = mean(1, 1) = 1; KL per dim (0.5, 0) -> mean 0.25 (not the sum 0.5); beta = 2 -> 1 + 2 * 0.25 = 1.5
    terms = beta_vae_loss(x_hat, x, mu, sigma, 2.0)
    torch.testing.assert_close(terms.loss, torch.tensor([1.5]))
    torch.testing.assert_close(terms.recon, torch.tensor([1.0]))
    torch.testing.assert_close(terms.kl, torch.tensor([[0.5, 0.0]]))


@settings(max_examples=30, deadline=None)
@given(n=st.integers(1, 5), z=st.integers(1, 6), seed=st.integers(0, 2**16))
def test_gaussian_kl_matches_torch_distributions_and_is_nonnegative(n: int, z: int, seed: int) -> None:
    g = torch.Generator().manual_seed(seed)
    mu, sigma = torch.randn(n, z, generator=g), torch.rand(n, z, generator=g) * 3 + 0.05
    kl = gaussian_kl(mu, sigma)
    ref = torch.distributions.kl_divergence(
        torch.distributions.Normal(mu, sigma), torch.distributions.Normal(torch.zeros_like(mu), torch.ones_like(mu))
    )
    torch.testing.assert_close(kl, ref, rtol=1e-5, atol=1e-5)
    assert bool((kl >= -1e-6).all())
    assert gaussian_kl(torch.zeros(n, z), torch.ones(n, z)).abs().max() == 0  # zero at the prior


def test_gaussian_kl_gradient_finite_at_sigma_zero() -> None:
    sigma = torch.zeros(2, 3, requires_grad=True)
    gaussian_kl(torch.zeros(2, 3), sigma).sum().backward()
    assert sigma.grad is not None and torch.isfinite(sigma.grad).all()


def test_first_linear_weight_norm_reads_the_z_columns() -> None:
    dec = nn.Sequential(nn.Linear(5, 4), nn.ELU(), nn.Linear(4, 2))
    with torch.no_grad():
        dec[0].weight.fill_(1.0)
    assert first_linear_weight_norm(dec).item() == pytest.approx(math.sqrt(20.0))  # 4 x 5 ones
    assert first_linear_weight_norm(dec, 3).item() == pytest.approx(math.sqrt(12.0))  # 4 x 3 ones
    with pytest.raises(ValueError, match=r"no nn\.Linear"):
        first_linear_weight_norm(nn.ELU())


def test_beta_vae_loss_module_outputs_and_keys() -> None:
    dec = nn.Linear(2, 2)
    loss = BetaVAELoss(BetaVAELossCfg(weight=2.0), suffix="e", decoder=dec)
    loss.set_keys(x_hat="h_hat", x="height_scan", mu="mu_pe", sigma="sigma_pe")
    mu = torch.tensor([[1.0, 0.0]], requires_grad=True)
    td = TensorDict(
        {"h_hat": torch.ones(1, 2), "height_scan": torch.zeros(1, 2), "mu_pe": mu, "sigma_pe": torch.ones(1, 2)}, [1]
    )
    out = loss(td)
    # beta_0 = 5: 1 + 5 * 0.25 = 2.25, weight 2 -> 4.5
    assert out["loss_vae_e"].item() == pytest.approx(4.5)
    assert out["beta_e"].item() == 5.0 and out["recon_e"].item() == pytest.approx(1.0)
    assert (out["kl_e_min"].item(), out["kl_e_max"].item(), out["kl_e"].item()) == pytest.approx((0.0, 0.5, 0.25))
    assert out["kl_e_active"].item() == 1.0
    assert out["decoder_wz_norm_e"].item() == pytest.approx(dec.weight.norm().item())
    out["loss_vae_e"].backward()
    assert mu.grad is not None and mu.grad[0, 0] > 0
    assert "decoder" not in dict(loss.named_modules())  # the decoder belongs to the policy
    loss.step_beta(1.0)  # error far above tau: beta falls
    assert loss(td)["beta_e"].item() < 5.0

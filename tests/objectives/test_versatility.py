from __future__ import annotations

import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from tensordict import TensorDict

from dwqpp.objectives.versatility import (
    VersatilityLoss,
    VersatilityLossCfg,
    gaussian_entropy,
    knn_entropy,
    posterior_entropy,
    versatility_objective,
)

LOG_2PI_E = math.log(2 * math.pi * math.e)  # 2.837877


def test_posterior_entropy_hand_computed() -> None:
    sigma = torch.tensor([[1.0, math.exp(-1.0)], [0.0, 1.0]])
    # row 0: log 1 + log e^-1 = -1, + (2 / 2) log(2 pi e) = -1 + 2.837877 = 1.837877
    # row 1: sigma = 0 clamped to 1e-6: log 1e-6 = -13.815511 -> -13.815511 + 2.837877 = -10.977634
    torch.testing.assert_close(posterior_entropy(sigma), torch.tensor([1.837877, -10.977634]))


def test_gaussian_entropy_hand_computed() -> None:
    z = torch.tensor([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]], dtype=torch.float64)
    # mean 0, Cov = Z^T Z / (4 - 1) = diag(2/3, 2/3); log det = 2 log(2/3) = -0.810930
    # H = 0.5 (2 * 2.837877 - 0.810930) = 2.432412
    assert gaussian_entropy(z, ridge=1e-12).item() == pytest.approx(0.5 * (2 * LOG_2PI_E + 2 * math.log(2 / 3)))
    assert gaussian_entropy(z, ridge=1e-12).item() == pytest.approx(2.432412, abs=1e-6)


def test_versatility_objective_hand_computed() -> None:
    # J = (1 - 0.1)(2 - 0.5) = 1.35; H(o) is parameter-free and dropped
    assert versatility_objective(torch.tensor(2.0), torch.tensor(0.5), lambda_e=0.1).item() == pytest.approx(1.35)


@pytest.mark.parametrize("d", [1, 2, 4])
def test_entropy_estimators_recover_a_known_gaussian(d: int) -> None:
    s = 0.5
    z = s * torch.randn(3000, d, generator=torch.Generator().manual_seed(d), dtype=torch.float64)
    true_h = 0.5 * d * (LOG_2PI_E + 2 * math.log(s))  # H(N(0, s^2 I))
    assert gaussian_entropy(z, ridge=1e-9).item() == pytest.approx(true_h, abs=0.05 * d)
    assert knn_entropy(z, k=3).item() == pytest.approx(true_h, abs=0.1 * d)


@settings(max_examples=20, deadline=None)
@given(d=st.integers(1, 4), seed=st.integers(0, 2**16), c=st.floats(0.2, 5.0), shift=st.floats(-3.0, 3.0))
def test_entropy_estimators_shift_invariant_and_scale_equivariant(d: int, seed: int, c: float, shift: float) -> None:
    # H(c z + b) = H(z) + d log c (exact for k-NN; for the Gaussian fit up to the ridge)
    z = torch.randn(40, d, generator=torch.Generator().manual_seed(seed), dtype=torch.float64)
    for est in (lambda x: gaussian_entropy(x, ridge=1e-12), lambda x: knn_entropy(x, k=2)):
        assert est(c * z + shift).item() == pytest.approx(est(z).item() + d * math.log(c), abs=1e-6)


@settings(max_examples=20, deadline=None)
@given(n=st.integers(1, 5), d=st.integers(1, 6), seed=st.integers(0, 2**16))
def test_posterior_entropy_matches_torch_normal(n: int, d: int, seed: int) -> None:
    sigma = 0.05 + torch.rand(n, d, generator=torch.Generator().manual_seed(seed))
    ref = torch.distributions.Normal(torch.zeros_like(sigma), sigma).entropy().sum(-1)
    torch.testing.assert_close(posterior_entropy(sigma), ref)


def test_gaussian_entropy_finite_for_tiny_or_collapsed_batches() -> None:
    assert torch.isfinite(gaussian_entropy(torch.zeros(1, 64)))  # ridge: log det(1e-3 I)
    assert torch.isfinite(gaussian_entropy(torch.ones(5, 64)))
    with pytest.raises(ValueError, match="k must be"):
        knn_entropy(torch.randn(3, 2), k=3)


@pytest.mark.parametrize("estimator", ["gaussian", "knn"])
def test_versatility_loss_gradients_spread_means_and_shrink_sigma(estimator: str) -> None:
    g = torch.Generator().manual_seed(0)
    mu = torch.randn(32, 8, generator=g).requires_grad_(True)
    log_sigma = torch.full((32, 8), -1.0, requires_grad=True)
    z = mu + log_sigma.exp() * torch.randn(32, 8, generator=g)  # stored-noise reparameterisation
    loss = VersatilityLoss(VersatilityLossCfg(estimator=estimator, knn_k=2))
    out = loss(TensorDict({"z_pe": z, "sigma_pe": log_sigma.exp()}, [32]))
    assert set(out.keys()) == {"loss_versatility", "entropy_z", "entropy_z_given_o", "versatility_gain"}
    torch.testing.assert_close(out["loss_versatility"], -(1 - 0.1) * out["versatility_gain"])  # weight 1
    out["loss_versatility"].backward()
    # descending the loss spreads the batch (radial step away from the batch mean) ...
    centred = (mu - mu.mean(0)).detach()
    assert (-mu.grad * centred).sum() > 0
    assert torch.isfinite(log_sigma.grad).all()


def test_versatility_loss_shrinks_the_posterior() -> None:
    # with z held fixed, loss = -(1 - 0.1) (H(z) - mean_n sum_d log sigma_nd - c) / Z, so
    # d loss / d log sigma_nd = 0.9 / (Z N) = 0.9 / (8 * 32) > 0: descending it lowers H(z|o)
    log_sigma = torch.full((32, 8), -1.0, requires_grad=True)
    z = torch.randn(32, 8, generator=torch.Generator().manual_seed(0))
    VersatilityLoss()(TensorDict({"z_pe": z, "sigma_pe": log_sigma.exp()}, [32]))["loss_versatility"].backward()
    torch.testing.assert_close(log_sigma.grad, torch.full((32, 8), 0.9 / (8 * 32)))


def test_versatility_loss_per_dim_scaling() -> None:
    z, sigma = torch.randn(16, 4, generator=torch.Generator().manual_seed(1)), torch.full((16, 4), 0.5)
    td = TensorDict({"z_pe": z, "sigma_pe": sigma}, [16])
    per_dim = VersatilityLoss()(td)
    total = VersatilityLoss(VersatilityLossCfg(per_dim=False))(td)
    torch.testing.assert_close(total["versatility_gain"], 4 * per_dim["versatility_gain"])
    # H(z|o) per dim = log 0.5 + 0.5 log(2 pi e) = -0.693147 + 1.418939 = 0.725791
    assert per_dim["entropy_z_given_o"].item() == pytest.approx(0.725791, abs=1e-6)

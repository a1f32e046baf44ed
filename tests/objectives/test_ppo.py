"""The plain-tensor PPO terms (objectives/ppo.py): a hand-computed case and properties; the comparison with
TorchRL's ClipPPOLoss on a whole agent is in test_fused_loss.py."""

from __future__ import annotations

import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from dwqpp.objectives.ppo import (
    clipped_ppo_terms,
    diag_normal_entropy,
    diag_normal_log_prob,
    standardize_advantage,
)


def test_hand_computed_case() -> None:
    # two samples, eps = 0.2: sample 0 ratio e^0.5 = 1.65 with A > 0 (clipped at 1.2), sample 1 ratio 1 with A < 0
    log_prob, prev = torch.tensor([0.5, 0.0]), torch.tensor([0.0, 0.0])
    adv = torch.tensor([[1.0], [-1.0]])                   # mean 0, unbiased std sqrt(2): A = (+-1/sqrt 2)
    entropy = torch.tensor([2.0, 4.0])
    value, old_value, target = torch.tensor([[1.0], [0.0]]), torch.tensor([[0.5], [0.0]]), torch.tensor([[2.0], [1.0]])
    out = clipped_ppo_terms(log_prob, prev, adv, entropy, value, old_value, target, clip_epsilon=0.2,
                            entropy_coeff=0.01, critic_coeff=0.5, value_clip=0.2)
    a = 1.0 / math.sqrt(2.0)
    gain0 = min(math.exp(0.5) * a, 1.2 * a)               # 1.2 a
    gain1 = min(1.0 * -a, 1.0 * -a)
    assert out["loss_objective"].item() == pytest.approx(-(gain0 + gain1) / 2, rel=1e-6)
    # value: sample 0 moved 0.5 from 0.5 -> clipped to 0.7: max((1 - 2)^2, (0.7 - 2)^2) = 1.69; sample 1: 1
    assert out["loss_critic"].item() == pytest.approx(0.5 * (1.69 + 1.0) / 2, rel=1e-6)
    assert out["value_clip_fraction"].item() == pytest.approx(0.5)
    assert out["loss_entropy"].item() == pytest.approx(-0.01 * 3.0, rel=1e-6)
    assert out["entropy"].item() == pytest.approx(3.0)
    assert out["clip_fraction"].item() == pytest.approx(0.5)
    assert out["kl_approx"].item() == pytest.approx(-0.25)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 64))
def test_normal_log_prob_and_entropy_match_torch_distributions(seed: int, n: int) -> None:
    g = torch.Generator().manual_seed(seed)
    loc, action = torch.randn(n, 12, generator=g), torch.randn(n, 12, generator=g)
    scale = torch.rand(n, 12, generator=g) + 0.05
    ref = torch.distributions.Independent(torch.distributions.Normal(loc, scale), 1)
    assert torch.equal(diag_normal_log_prob(action, loc, scale), ref.log_prob(action))
    torch.testing.assert_close(diag_normal_entropy(scale), ref.entropy(), rtol=1e-6, atol=1e-6)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 64), eps=st.floats(0.05, 0.5))
def test_properties(seed: int, n: int, eps: float) -> None:
    g = torch.Generator().manual_seed(seed)
    prev = torch.randn(n, generator=g)
    log_prob = (prev + 0.5 * torch.randn(n, generator=g)).requires_grad_()
    adv = torch.randn(n, 1, generator=g)
    value = torch.randn(n, 1, generator=g).requires_grad_()
    old_value, target = torch.randn(n, 1, generator=g), torch.randn(n, 1, generator=g)
    entropy = torch.rand(n, generator=g)
    out = clipped_ppo_terms(log_prob, prev, adv, entropy, value, old_value, target, clip_epsilon=eps,
                            entropy_coeff=0.0, critic_coeff=1.0, value_clip=eps)
    # the clipped value loss is pessimistic: never below the plain squared error
    assert out["loss_critic"].item() >= ((value - target) ** 2).mean().item() - 1e-6
    # samples whose ratio left [1 - eps, 1 + eps] on the side the advantage favours get no policy gradient
    (grad,) = torch.autograd.grad(out["loss_objective"], log_prob)
    a = standardize_advantage(adv)[:, 0]
    r = (log_prob - prev).detach().exp()
    frozen = ((r > 1 + eps) & (a > 0)) | ((r < 1 - eps) & (a < 0))
    assert torch.all(grad[frozen] == 0)
    # elsewhere the gradient is -r A / n (d/dlogp of -mean(r A))
    torch.testing.assert_close(grad[~frozen], (-r * a / n)[~frozen], rtol=1e-5, atol=1e-7)
    # ratio 1 everywhere: the objective is -mean of the standardized advantage = 0, nothing clipped
    same = clipped_ppo_terms(prev, prev, adv, entropy, value, old_value, target, clip_epsilon=eps,
                             entropy_coeff=0.0, critic_coeff=1.0)
    assert abs(same["loss_objective"].item()) < 1e-5
    assert same["clip_fraction"].item() == 0.0 and same["kl_approx"].item() == 0.0
    assert "value_clip_fraction" not in same


def test_unknown_critic_loss_is_refused() -> None:
    x = torch.zeros(2)
    with pytest.raises(ValueError, match="loss_critic_type"):
        clipped_ppo_terms(x, x, x[:, None], x, x[:, None], x[:, None], x[:, None], clip_epsilon=0.2,
                          entropy_coeff=0.0, critic_coeff=1.0, loss_critic_type="huber")

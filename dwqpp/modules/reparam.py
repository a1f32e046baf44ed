"""Constrained reparameterization (DreamWaQ++ Eq. 5, Sec. Multi-Modal Mixer).

z ~ N(g_mu(x), g_sigma(x)) with sigma_min <= g_sigma(x) <= sigma_max (the paper sets [0, 5]); it is used by every
stochastic layer (z^p, z^pe). The noise eps can be passed in, so a rollout can store it and the PPO update recompute
the same z; ``deterministic`` gives z = mu (deployment, evaluation).

Choice (paper silent): the head predicts log sigma, which is clamped to [log sigma_min, log sigma_max] *before* the
exponential. Clamping after ``exp`` would give 0 * inf = NaN gradients when log sigma overflows (inputs of 1e6);
clamping the log is the same hard constraint on sigma and stays finite. With sigma_min = 0 the lower bound is
log 0 = -inf, i.e. no lower clamp (exp never returns a negative).
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn


def constrained_reparameterize(
    mu: Tensor, sigma: Tensor, eps: Tensor, sigma_min: float = 0.0, sigma_max: float = 5.0
) -> Tensor:
    """z = mu + clamp(sigma, sigma_min, sigma_max) * eps (DreamWaQ++ Eq. 5, constrained reparameterization).

    Args:
        mu: mean g_mu(x), [N, Z].
        sigma: standard deviation g_sigma(x), [N, Z] (clamped here as well, so any sigma is safe).
        eps: standard-normal noise, [N, Z].
        sigma_min: lower bound on sigma.
        sigma_max: upper bound on sigma.

    Returns:
        z, [N, Z].
    """
    return mu + sigma.clamp(sigma_min, sigma_max) * eps


def sample_eps(like: Tensor, dim: int, deterministic: bool = False, generator: torch.Generator | None = None) -> Tensor:
    """eps ~ N(0, I), [N, dim] with N, dtype and device of ``like`` [N, ...]; zeros when ``deterministic``.

    ``generator`` makes the draw reproducible (``None``: the global RNG).
    """
    if deterministic:
        return like.new_zeros(like.shape[0], dim)
    return torch.randn(like.shape[0], dim, generator=generator, dtype=like.dtype, device=like.device)


class GaussianHead(nn.Module):
    """x -> (z, mu, sigma) with z ~ N(mu, sigma), sigma in [sigma_min, sigma_max] (DreamWaQ++ Eq. 5).

    Args:
        in_dim: input features.
        out_dim: latent size Z.
        sigma_min: lower bound on sigma (paper: 0).
        sigma_max: upper bound on sigma (paper: 5).
    """

    def __init__(self, in_dim: int, out_dim: int, sigma_min: float = 0.0, sigma_max: float = 5.0) -> None:
        super().__init__()
        if not 0.0 <= sigma_min < sigma_max:
            raise ValueError(f"need 0 <= sigma_min < sigma_max, got sigma_min={sigma_min}, sigma_max={sigma_max}")
        self.mu = nn.Linear(in_dim, out_dim)
        self.log_sigma = nn.Linear(in_dim, out_dim)
        self.sigma_min, self.sigma_max = sigma_min, sigma_max
        self.log_sigma_min = math.log(sigma_min) if sigma_min > 0 else -math.inf
        self.log_sigma_max = math.log(sigma_max)
        self.out_dim = out_dim

    def forward(
        self, x: Tensor, eps: Tensor | None = None, deterministic: bool = False
    ) -> tuple[Tensor, Tensor, Tensor]:
        """Sample the latent.

        Args:
            x: input, [N, in_dim].
            eps: noise [N, Z]; ``None`` draws it from the global RNG (callers that store the noise pass it in).
            deterministic: return z = mu (eps ignored).

        Returns:
            (z, mu, sigma), each [N, Z]; sigma already clamped.
        """
        mu = self.mu(x)  # [N, Z]
        log_sigma = self.log_sigma(x).clamp(self.log_sigma_min, self.log_sigma_max)  # [N, Z]
        sigma = log_sigma.exp()  # [N, Z], in [sigma_min, sigma_max]
        if deterministic:
            return mu, mu, sigma
        if eps is None:
            eps = sample_eps(mu, self.out_dim)
        return constrained_reparameterize(mu, sigma, eps, self.sigma_min, self.sigma_max), mu, sigma

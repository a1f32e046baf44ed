"""Adaptive β schedule of the β-VAE losses (DreamWaQ++ Eq. 10-11, Sec. VAE Loss)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import Tensor, nn


def adapt_beta(beta: Tensor, recon: Tensor, *, delta: float, tau: float, beta_min: float, beta_max: float) -> Tensor:
    """k = exp(δ·(τ − L_recon)), β ← clip(k·β, β_min, β_max) (DreamWaQ++ Eq. 10-11). Returns β with ``beta``'s shape.

    A reconstruction error above τ gives k < 1 (β falls, the decoder may reconstruct more accurately); below τ, k > 1
    (β rises, the latent is pushed towards the prior / disentanglement).

    Args:
        beta: current β (0-d or any shape, broadcast with ``recon``).
        recon: reconstruction loss L_recon of the iteration (same units as ``tau``).
        delta: δ > 0, learning rate of k (1 / units of L_recon).
        tau: τ, allowed reconstruction error.
        beta_min: lower clip bound β_min.
        beta_max: upper clip bound β_max.
    """
    k = torch.exp(delta * (tau - recon.detach()))  # Eq. 10
    return (k * beta).clamp(beta_min, beta_max)  # Eq. 11


@dataclass(frozen=True, kw_only=True)
class AdaptiveBetaCfg:
    """β schedule of one β-VAE (DreamWaQ++ Eq. 10-11). The paper gives only β = 5 (fixed, L^p_VAE); δ, τ, β_min and
    β_max are ours (docs/reference.md, "Adaptive beta").

    The defaults are sized for the height reconstruction L^e (MSE of h_t in [m²]): τ = (5 cm)² tolerates a 5 cm RMS
    error, of the order of the "medium" point-cloud noise (docs/reference.md, "Observation noise"). δ = 0.05 / τ
    fixes the speed in units of τ: β rises by at most 5 % per iteration (L_recon = 0), falls by 5 % at L_recon = 2τ,
    and collapses to β_min in a few iterations while the reconstruction is still poor (L_recon >> τ, early training).
    [β_min, β_max] = [0.1, 10] spans two decades around the paper's β = 5; β_min > 0 keeps some prior pull (KL
    averaged over dims, docs/reference.md, "KL reduction"). See :func:`proprio_beta_cfg` for the L^p_VAE defaults.
    """

    adaptive: bool = True  # False: β stays at beta_init (the paper's fixed β for L^p_VAE)
    beta_init: float = 5.0  # β_0 (paper: β = 5.0)
    tau: float = 2.5e-3  # τ, allowed reconstruction error [units of L_recon; m² for heights]
    delta: float = 20.0  # δ, learning rate of k [1 / units of L_recon]; δ·τ = 0.05
    beta_min: float = 0.1  # β_min
    beta_max: float = 10.0  # β_max

    def __post_init__(self) -> None:
        if not self.delta > 0.0:
            raise ValueError(f"delta (δ) must be > 0, got {self.delta}")
        if not self.tau >= 0.0:
            raise ValueError(f"tau (τ) must be >= 0, got {self.tau}")
        if not 0.0 <= self.beta_min <= self.beta_max < math.inf:
            raise ValueError(f"need 0 <= beta_min <= beta_max < inf, got [{self.beta_min}, {self.beta_max}]")
        if not self.beta_min <= self.beta_init <= self.beta_max:
            raise ValueError(
                f"beta_init must be in [beta_min, beta_max] = [{self.beta_min}, {self.beta_max}], got {self.beta_init}"
            )


def proprio_beta_cfg() -> AdaptiveBetaCfg:
    """β of L^p_VAE: fixed β = 5 as in the paper (Sec. VAE Loss). Switch ``adaptive`` on to schedule it; τ = 0.05 is
    then an MSE of the scaled 45-d observation (about a 0.22 RMS error per entry), δ = 0.05 / τ as for the heights."""
    return AdaptiveBetaCfg(adaptive=False, beta_init=5.0, tau=0.05, delta=1.0)


class AdaptiveBeta(nn.Module):
    """Stateful wrapper of :func:`adapt_beta`: β lives in a buffer (``state_dict`` carries it for resume).

    The recipe calls :meth:`step` once per iteration with that iteration's mean reconstruction loss; the losses read
    :attr:`beta`. With ``cfg.adaptive`` off, :meth:`step` leaves β at ``beta_init``.
    """

    beta: Tensor

    def __init__(self, cfg: AdaptiveBetaCfg | None = None) -> None:
        super().__init__()
        self.cfg = cfg if cfg is not None else AdaptiveBetaCfg()
        self.register_buffer("beta", torch.tensor(self.cfg.beta_init))

    @torch.no_grad()
    def step(self, recon: Tensor | float) -> Tensor:
        """One application of Eq. 10-11 with L_recon = ``recon`` (a scalar); returns the new β (0-d copy)."""
        if self.cfg.adaptive:
            recon_t = torch.as_tensor(recon, dtype=self.beta.dtype, device=self.beta.device)
            c = self.cfg
            self.beta.copy_(
                adapt_beta(self.beta, recon_t, delta=c.delta, tau=c.tau, beta_min=c.beta_min, beta_max=c.beta_max)
            )
        return self.beta.clone()

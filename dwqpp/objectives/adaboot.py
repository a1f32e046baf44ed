"""AdaBoot: adaptive bootstrapping of the estimated velocity (DreamWaQ++ Eq. 7, Sec. Estimation Loss; DreamWaQ)."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor, nn


def adaboot_probability(returns: Tensor, *, mean_eps: float = 1e-6) -> Tensor:
    """p_boot = 1 - tanh(CV(R)), CV(R) = std(R) / |mean(R)| (DreamWaQ++ Eq. 7). Returns a 0-d tensor in [0, 1].

    R holds the m envs' cumulative (episode) rewards. std is the sample standard deviation (Bessel-corrected).
    Degenerate inputs fall back to p_boot = 0, i.e. the actor always gets the ground-truth velocity, which is the safe
    side of Eq. 7 (bootstrapping is meant to start only once the returns are consistent):

    - non-finite entries of R are ignored;
    - m < 2 finite entries: the spread is unknown, p_boot = 0;
    - |mean(R)| < ``mean_eps``: CV is undefined (0/0) or huge, p_boot = 0 (the limit of 1 - tanh(CV) as CV -> inf).

    Args:
        returns: cumulative rewards R, any shape (flattened to [m]).
        mean_eps: |mean(R)| below this counts as zero.

    Returns:
        p_boot, a 0-d tensor on ``returns``' device, in [0, 1].
    """
    R = returns.detach().reshape(-1)  # [m]
    R = R[torch.isfinite(R)]
    if R.numel() < 2:
        return torch.zeros((), dtype=returns.dtype, device=returns.device)
    mean_abs = R.mean().abs()
    cv = R.std(correction=1) / mean_abs.clamp_min(mean_eps)
    p_boot = 1.0 - torch.tanh(cv)
    return torch.where(mean_abs < mean_eps, torch.zeros_like(p_boot), p_boot).clamp(0.0, 1.0)


def sample_boot_mask(p_boot: Tensor | float, n: int, *, generator: torch.Generator) -> Tensor:
    """boot_i ~ Bernoulli(p_boot) (DreamWaQ++ Eq. 7): True where the actor gets ṽ_t instead of v_t. Returns [n].

    Args:
        p_boot: bootstrapping probability in [0, 1] (0-d tensor or float).
        n: number of samples (robots).
        generator: source of randomness; the mask lives on its device.
    """
    u = torch.rand(n, generator=generator, device=generator.device)  # u ~ U[0, 1)
    return u < torch.as_tensor(p_boot, device=generator.device)  # [n] bool


@dataclass(frozen=True, kw_only=True)
class AdaBootCfg:
    """AdaBoot (DreamWaQ++ Eq. 7)."""

    mean_eps: float = 1e-6  # |mean(R)| below this -> p_boot = 0 (CV undefined)
    p_init: float = 0.0  # p_boot before the first update (no evidence yet: ground-truth velocity)

    def __post_init__(self) -> None:
        if not self.mean_eps > 0.0:
            raise ValueError(f"mean_eps must be > 0, got {self.mean_eps}")
        if not 0.0 <= self.p_init <= 1.0:
            raise ValueError(f"p_init must be in [0, 1], got {self.p_init}")


class AdaBoot(nn.Module):
    """Stateful wrapper of :func:`adaboot_probability` and :func:`sample_boot_mask`; p_boot lives in a buffer.

    The recipe calls :meth:`update` once per iteration with the returns of the m envs, and the rollout policy draws the
    per-sample mask with :meth:`sample` and stores it as ``boot_mask`` so that the PPO update replays the same choice.
    ``state_dict`` carries p_boot for checkpoint/resume.
    """

    p_boot: Tensor

    def __init__(self, cfg: AdaBootCfg | None = None) -> None:
        super().__init__()
        self.cfg = cfg if cfg is not None else AdaBootCfg()
        self.register_buffer("p_boot", torch.tensor(self.cfg.p_init))

    def update(self, returns: Tensor) -> Tensor:
        """Sets p_boot from the cumulative rewards R (any shape) and returns it (0-d)."""
        self.p_boot.copy_(adaboot_probability(returns, mean_eps=self.cfg.mean_eps))
        return self.p_boot.clone()

    def sample(self, n: int, *, generator: torch.Generator) -> Tensor:
        """Draws the boot mask [n] (bool) with the current p_boot; the ``boot_mask`` key holds it as [N, 1]."""
        return sample_boot_mask(self.p_boot, n, generator=generator)

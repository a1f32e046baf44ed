"""Versatility gain and combined skill-discovery objective (DreamWaQ++ Eq. 13-14, Sec. Skill Discovery)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.utils import NestedKey
from torch import Tensor
from torchrl.objectives import LossModule

from dwqpp import keys
from dwqpp.objectives.vae import SIGMA_MIN

LOG_2PI_E = math.log(2.0 * math.pi * math.e)
Estimator = Literal["gaussian", "knn"]


def posterior_entropy(sigma: Tensor) -> Tensor:
    """H(z | o) = Σ_d log σ_d + (Z/2)·log(2πe) for q(z | o) = N(μ, diag σ²) (DreamWaQ++ Eq. 13, 2nd term). Returns [N].

    Args:
        sigma: posterior standard deviation, [N, Z]; clamped to ``SIGMA_MIN`` inside the log.

    Returns:
        Differential entropy of each sample's posterior [nats]; the batch mean estimates H(z^pe | o^pe).
    """
    return sigma.clamp_min(SIGMA_MIN).log().sum(-1) + 0.5 * sigma.shape[-1] * LOG_2PI_E  # [N]


def gaussian_entropy(z: Tensor, *, ridge: float = 1e-3) -> Tensor:
    """H(z) ≈ ½·log det(2πe·Σ̂), Σ̂ = Cov_batch(z) + ridge·I (DreamWaQ++ Eq. 13, 1st term; Gaussian fit). Returns 0-d.

    The entropy of the Gaussian with the batch covariance upper-bounds the true H(z) and is smooth in z. The ridge
    keeps the log-det finite when N ≤ Z or the latent collapses.

    Args:
        z: latent samples, [N, Z], N ≥ 1.
        ridge: λ_r > 0 added to the diagonal of Σ̂.
    """
    n, d = z.shape
    zc = z - z.mean(0, keepdim=True)  # [N, Z]
    cov = zc.T @ zc / max(n - 1, 1) + ridge * torch.eye(d, dtype=z.dtype, device=z.device)  # [Z, Z]
    log_det = 2.0 * torch.linalg.cholesky(cov).diagonal().log().sum()  # SPD by construction
    return 0.5 * (d * LOG_2PI_E + log_det)


def knn_entropy(z: Tensor, *, k: int = 3) -> Tensor:
    """H(z) ≈ ψ(N) − ψ(k) + log c_Z + (Z/N)·Σ_i log ε_i (Kozachenko & Leonenko 1987; DreamWaQ++ Eq. 13). Returns 0-d.

    ε_i is the Euclidean distance from z_i to its k-th nearest neighbour in the batch and c_Z = π^{Z/2} / Γ(Z/2 + 1)
    the volume of the unit Z-ball. Non-parametric and differentiable through ε_i, but O(N²) in memory and noisier
    than :func:`gaussian_entropy` for Z = 64.

    Args:
        z: latent samples, [N, Z], N > k.
        k: neighbour order, 1 ≤ k < N.
    """
    n, d = z.shape
    if not 1 <= k < n:
        raise ValueError(f"k must be in [1, N - 1] = [1, {n - 1}], got {k}")
    dist = torch.cdist(z, z)  # [N, N]
    dist = dist + torch.diag(torch.full((n,), math.inf, dtype=z.dtype, device=z.device))  # exclude self
    eps = dist.topk(k, dim=-1, largest=False).values[:, -1]  # [N] k-th neighbour distance
    log_c = 0.5 * d * math.log(math.pi) - math.lgamma(0.5 * d + 1.0)
    digamma = torch.special.digamma(torch.tensor([float(n), float(k)], dtype=z.dtype, device=z.device))
    return digamma[0] - digamma[1] + log_c + d * eps.clamp_min(1e-12).log().mean()


def versatility_objective(h_z: Tensor, h_z_given_o: Tensor, *, lambda_e: float) -> Tensor:
    """J = (1 − λ_e)·H(z) − (1 − λ_e)·H(z | o) + λ_e·H(o) (DreamWaQ++ Eq. 14) without the H(o) term.

    H(o^pe) does not depend on any parameter and is dropped, so J = (1 − λ_e)·G with G = H(z) − H(z | o) the
    versatility gain (Eq. 13): λ_e only rescales the gain. The loss is −J.

    Args:
        h_z: H(z^pe) estimate (0-d).
        h_z_given_o: H(z^pe | o^pe) estimate (0-d).
        lambda_e: λ_e ∈ [0, 1] (paper: 0.1; 0.2 for the large-obstacle variant).
    """
    return (1.0 - lambda_e) * (h_z - h_z_given_o)


@dataclass(frozen=True, kw_only=True)
class VersatilityLossCfg:
    """Skill-discovery objective (DreamWaQ++ Eq. 13-14); loss = −weight·J."""

    weight: float = 1.0  # multiplier of −J in the total loss
    lambda_e: float = 0.1  # λ_e (paper: 0.1)
    estimator: Estimator = "gaussian"  # H(z) from the batch: Gaussian-fit log-det or k-NN (Kozachenko-Leonenko)
    ridge: float = 1e-3  # diagonal ridge of the Gaussian fit
    knn_k: int = 3  # k of the k-NN estimator
    knn_max_samples: int = 2048  # the k-NN estimator uses the first M samples of the (shuffled) minibatch: O(M²)
    per_dim: bool = True  # divide entropies by Z (nats per latent dim, like the KL: docs/reference.md, "KL reduction")

    def __post_init__(self) -> None:
        if not self.weight >= 0.0:
            raise ValueError(f"weight must be >= 0, got {self.weight}")
        if not 0.0 <= self.lambda_e <= 1.0:
            raise ValueError(f"lambda_e (λ_e) must be in [0, 1], got {self.lambda_e}")
        if self.estimator not in ("gaussian", "knn"):
            raise ValueError(f"estimator must be 'gaussian' or 'knn', got {self.estimator!r}")
        if not self.ridge > 0.0:
            raise ValueError(f"ridge must be > 0, got {self.ridge}")
        if self.knn_k < 1 or self.knn_max_samples <= self.knn_k:
            raise ValueError(
                f"need 1 <= knn_k < knn_max_samples, got knn_k={self.knn_k}, knn_max_samples={self.knn_max_samples}"
            )


class VersatilityLoss(LossModule):
    """TorchRL wrapper of :func:`versatility_objective`: writes ``loss_versatility`` = −weight·J and the diagnostics
    ``entropy_z``, ``entropy_z_given_o`` and ``versatility_gain`` (G, Eq. 13), per latent dim if ``cfg.per_dim``.

    Keys (``set_keys``): ``z`` ("z_pe", [N, Z], the sampled latent) and ``sigma`` ("sigma_pe", [N, Z]).
    """

    @dataclass
    class _AcceptedKeys:
        z: NestedKey = keys.Z_PE
        sigma: NestedKey = keys.SIGMA_PE

    default_keys = _AcceptedKeys

    def __init__(self, cfg: VersatilityLossCfg | None = None) -> None:
        super().__init__()
        self.cfg = cfg if cfg is not None else VersatilityLossCfg()

    def terms(self, get: Callable[[NestedKey], Tensor]) -> dict[str, Tensor]:
        """−weight·J and the entropy estimates, reading the inputs with ``get(key)`` (a tensordict's ``get`` or a
        dict's ``__getitem__``: the fused update calls it on plain tensors)."""
        c = self.cfg
        z, sigma = get(self.tensor_keys.z), get(self.tensor_keys.sigma)  # [N, Z]  # pyright: ignore[reportAttributeAccessIssue]
        if c.estimator == "gaussian":
            h_z = gaussian_entropy(z, ridge=c.ridge)
        else:
            h_z = knn_entropy(z[: c.knn_max_samples], k=c.knn_k)
        h_zo = posterior_entropy(sigma).mean()
        if c.per_dim:
            h_z, h_zo = h_z / z.shape[-1], h_zo / z.shape[-1]
        j = versatility_objective(h_z, h_zo, lambda_e=c.lambda_e)
        return {
            "loss_versatility": -c.weight * j,
            "entropy_z": h_z.detach(),
            "entropy_z_given_o": h_zo.detach(),
            "versatility_gain": (h_z - h_zo).detach(),
        }

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Returns −weight·J and the entropy estimates."""
        return TensorDict(self.terms(tensordict.get))

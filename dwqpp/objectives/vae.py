"""β-VAE losses of the context encoder (DreamWaQ++ Eq. 8-9, Sec. VAE Loss)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

from tensordict import TensorDict, TensorDictBase
from tensordict.utils import NestedKey
from torch import Tensor, nn
from torchrl.objectives import LossModule

from dwqpp import keys
from dwqpp.objectives.adaptive_beta import AdaptiveBeta, AdaptiveBetaCfg

SIGMA_MIN = 1e-6  # σ is clamped to this inside logarithms (Eq. 5 allows σ = 0)
ACTIVE_KL = 0.01  # [nats] a latent dim whose batch-mean KL exceeds this counts as "active" (not collapsed)


def gaussian_kl(mu: Tensor, sigma: Tensor) -> Tensor:
    """KL(N(μ, σ²) ‖ N(0, 1)) = ½(σ² + μ² − 1) − log σ per latent dim (DreamWaQ++ Eq. 8-9 regulariser). Returns [N, Z].

    Args:
        mu: posterior mean μ, [N, Z].
        sigma: posterior standard deviation σ ≥ 0, [N, Z]; clamped to ``SIGMA_MIN`` inside the log only.
    """
    return 0.5 * (sigma.pow(2) + mu.pow(2) - 1.0) - sigma.clamp_min(SIGMA_MIN).log()  # [N, Z]


class BetaVAETerms(NamedTuple):
    """Per-sample parts of a β-VAE loss."""

    loss: Tensor  # [N] recon + β·mean_z KL
    recon: Tensor  # [N] reconstruction MSE, mean over features
    kl: Tensor  # [N, Z] KL per latent dim


def beta_vae_loss(x_hat: Tensor, x: Tensor, mu: Tensor, sigma: Tensor, beta: Tensor | float) -> BetaVAETerms:
    """L = MSE(x̃, x) + β·KL(q(z | ·) ‖ N(0, I)) (DreamWaQ++ Eq. 8 with x = o_{t+1}, Eq. 9 with x = h_t).

    Both the MSE and the KL are averaged over their feature / latent dims (docs/reference.md, "KL reduction"): a sum
    over the Z latent dims would multiply β by Z and collapse the posterior.

    Args:
        x_hat: reconstruction x̃ (õ_{t+1} [N, 45] or h̃_t [N, 187]).
        x: target x (o_{t+1} or h_t), same shape; not differentiated.
        mu: posterior mean, [N, Z].
        sigma: posterior standard deviation, [N, Z].
        beta: KL weight β (0-d tensor or float).

    Returns:
        :class:`BetaVAETerms` with the per-sample loss [N], reconstruction [N] and per-dim KL [N, Z].
    """
    recon = (x_hat - x.detach()).pow(2).mean(-1)  # [N]
    kl = gaussian_kl(mu, sigma)  # [N, Z]
    return BetaVAETerms(loss=recon + beta * kl.mean(-1), recon=recon, kl=kl)


def first_linear_weight_norm(module: nn.Module, in_features: int | None = None) -> Tensor:
    """Frobenius norm ‖W_z‖ of the first ``nn.Linear`` of ``module``, the decoder layer reading z. Returns 0-d.

    A decoder whose z-weights shrink towards 0 ignores z: a symptom of posterior collapse.

    Args:
        module: the decoder.
        in_features: keep only the first ``in_features`` input columns (z comes first in a decoder reading
            [z, other inputs], e.g. [z^p, v_hat]); ``None``: all columns.
    """
    for m in module.modules():
        if isinstance(m, nn.Linear):
            return m.weight.detach()[:, :in_features].norm()
    raise ValueError(f"{type(module).__name__} has no nn.Linear layer")


@dataclass(frozen=True, kw_only=True)
class BetaVAELossCfg:
    """One β-VAE term (DreamWaQ++ Eq. 8 or 9) and its β schedule (Eq. 10-11)."""

    weight: float = 1.0  # multiplier of the term in the total loss
    beta: AdaptiveBetaCfg = field(default_factory=AdaptiveBetaCfg)  # β and its schedule (Eq. 10-11)

    def __post_init__(self) -> None:
        if not self.weight >= 0.0:
            raise ValueError(f"weight must be >= 0, got {self.weight}")


class BetaVAELoss(LossModule):
    """TorchRL wrapper of :func:`beta_vae_loss`; owns β (:class:`AdaptiveBeta`, stepped by the recipe).

    Writes ``loss_vae_<s>`` and the diagnostics ``recon_<s>``, ``kl_<s>`` (mean over dims and batch), ``kl_<s>_min``,
    ``kl_<s>_max`` (over the batch-mean KL per dim), ``kl_<s>_active`` (dims above ``ACTIVE_KL``), ``beta_<s>`` and,
    given a decoder, ``decoder_wz_norm_<s>`` (:func:`first_linear_weight_norm` over its first Z input columns), with
    ``<s>`` the suffix.
    Keys (``set_keys``): ``x_hat``, ``x``, ``mu``, ``sigma``; defaults are those of L^p_VAE (Eq. 8).

    Args:
        cfg: weight and β schedule.
        suffix: name of the term in the output keys ("p" for Eq. 8, "e" for Eq. 9).
        decoder: the decoder module, only read for ``decoder_wz_norm_<s>`` (kept unregistered: its parameters belong
            to the policy).
    """

    @dataclass
    class _AcceptedKeys:
        x_hat: NestedKey = keys.O_NEXT_HAT
        x: NestedKey = ("next", keys.PROPRIO)
        mu: NestedKey = keys.MU_P
        sigma: NestedKey = keys.SIGMA_P

    default_keys = _AcceptedKeys
    decoder: nn.Module | None

    def __init__(
        self, cfg: BetaVAELossCfg | None = None, *, suffix: str = "p", decoder: nn.Module | None = None
    ) -> None:
        super().__init__()
        self.cfg = cfg if cfg is not None else BetaVAELossCfg()
        self.suffix = suffix
        self.beta = AdaptiveBeta(self.cfg.beta)
        object.__setattr__(self, "decoder", decoder)  # unregistered on purpose (see Args)

    def terms(self, get: Callable[[NestedKey], Tensor]) -> dict[str, Tensor]:
        """The weighted batch mean of :func:`beta_vae_loss` and its diagnostics, reading the inputs with ``get(key)``
        (a tensordict's ``get`` or a dict's ``__getitem__``: the fused update calls it on plain tensors)."""
        k, s = self.tensor_keys, self.suffix
        beta = self.beta.beta
        terms = beta_vae_loss(get(k.x_hat), get(k.x), get(k.mu), get(k.sigma), beta)  # pyright: ignore[reportAttributeAccessIssue]
        kl_dim = terms.kl.detach().mean(0)  # [Z]
        out = {
            f"loss_vae_{s}": self.cfg.weight * terms.loss.mean(),
            f"recon_{s}": terms.recon.detach().mean(),
            f"kl_{s}": kl_dim.mean(),
            f"kl_{s}_min": kl_dim.min(),
            f"kl_{s}_max": kl_dim.max(),
            f"kl_{s}_active": (kl_dim > ACTIVE_KL).sum().to(kl_dim.dtype),
            f"beta_{s}": beta.detach().clone(),
        }
        if self.decoder is not None:
            out[f"decoder_wz_norm_{s}"] = first_linear_weight_norm(self.decoder, kl_dim.numel()).to(kl_dim.device)
        return out

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Returns the weighted batch mean of :func:`beta_vae_loss` and its diagnostics."""
        return TensorDict(self.terms(tensordict.get))

    def step_beta(self, recon: Tensor | float) -> Tensor:
        """Applies Eq. 10-11 once (per iteration) with L_recon = ``recon``; returns the new β."""
        return self.beta.step(recon)

"""DreamWaQ++ training loss: clipped PPO (Eq. 1) plus the context-encoder objectives (Eq. 6, 8, 9, 12, 14).

One minibatch runs the context encoder once. TorchRL 0.14's ``ClipPPOLoss.forward`` starts with
``tensordict.clone(False)`` and calls ``actor.get_dist`` on that shallow copy, so everything the actor's
TensorDictModule writes (``v_hat``, ``z_p``, ``mu_p``, ..., ``h_hat``) lands in the copy and is dropped with it; the
returned tensordict holds only ``loss_*`` and diagnostics, and the caller's tensordict is left untouched (nested
sub-tensordicts are shallow-copied too). :class:`DreamWaQppLoss` therefore puts a forward hook on the actor's latent
module for the duration of the PPO call and keeps the outputs of its first call, graph included: the auxiliary terms
read those tensors instead of running the encoder a second time. (With ``delay_actor=True`` PPO calls the actor a
second time with the proximal parameters under ``no_grad``; only the first, differentiable call is kept.)

Stochastic latents are replayed, not redrawn: the rollout policy stores its noise (``eps_p`` [N, 32], ``eps_pe``
[N, 64]) and the AdaBoot choice (``boot_mask`` [N, 1]) in the tensordict and the actor's TensorDictModule reads them
back, so the update recomputes the z and v of the rollout (the PPO ratio is exactly 1 before the first step).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import torch
from tensordict import TensorDictBase
from tensordict.nn import ProbabilisticTensorDictSequential, TensorDictModuleBase
from tensordict.utils import NestedKey
from torch import Tensor, nn
from torchrl.objectives import ClipPPOLoss, LossModule

from dwqpp import keys
from dwqpp.objectives.adaboot import AdaBoot, AdaBootCfg
from dwqpp.objectives.adaptive_beta import proprio_beta_cfg
from dwqpp.objectives.contrastive import ContrastiveLoss, ContrastiveLossCfg
from dwqpp.objectives.estimation import EstimationLoss, EstimationLossCfg
from dwqpp.objectives.vae import BetaVAELoss, BetaVAELossCfg
from dwqpp.objectives.versatility import VersatilityLoss, VersatilityLossCfg


@dataclass(frozen=True, kw_only=True)
class ClipPPOCfg:
    """Clipped PPO (Schulman 2017, Eq. 7; DreamWaQ++ Eq. 1) with legged_gym's settings (docs/reference.md, "PPO
    settings")."""

    clip_epsilon: float = 0.2  # ε of the ratio clip
    entropy_coeff: float = 0.01  # weight of -H(π)
    critic_coeff: float = 1.0  # weight of the value loss
    loss_critic_type: str = "l2"  # "l1" | "l2" | "smooth_l1"
    clip_value: bool = True  # clipped value loss with the same ε (legged_gym / rsl_rl)
    normalize_advantage: bool = True  # per minibatch

    def __post_init__(self) -> None:
        if not 0.0 < self.clip_epsilon < 1.0:
            raise ValueError(f"clip_epsilon must be in (0, 1), got {self.clip_epsilon}")
        if self.entropy_coeff < 0.0 or self.critic_coeff < 0.0:
            raise ValueError(
                f"entropy_coeff and critic_coeff must be >= 0, got {self.entropy_coeff}, {self.critic_coeff}"
            )
        if self.loss_critic_type not in ("l1", "l2", "smooth_l1"):
            raise ValueError(f"loss_critic_type must be 'l1', 'l2' or 'smooth_l1', got {self.loss_critic_type!r}")


@dataclass(frozen=True, kw_only=True)
class DreamWaQppLossCfg:
    """Weights and switches of every term; a term set to ``None`` is not computed (ablations, blind DreamWaQ)."""

    ppo: ClipPPOCfg = field(default_factory=ClipPPOCfg)
    estimation: EstimationLossCfg | None = field(default_factory=EstimationLossCfg)  # Eq. 6
    vae_p: BetaVAELossCfg | None = field(default_factory=lambda: BetaVAELossCfg(beta=proprio_beta_cfg()))  # Eq. 8
    vae_e: BetaVAELossCfg | None = field(default_factory=BetaVAELossCfg)  # Eq. 9 (adaptive β, Eq. 10-11)
    contrastive: ContrastiveLossCfg | None = field(default_factory=ContrastiveLossCfg)  # Eq. 12
    versatility: VersatilityLossCfg | None = field(default_factory=VersatilityLossCfg)  # Eq. 13-14
    adaboot: AdaBootCfg = field(default_factory=AdaBootCfg)  # Eq. 7 (p_boot is stored and logged here)


def dreamwaq_loss_cfg() -> DreamWaQppLossCfg:
    """Blind DreamWaQ: PPO + estimation + L^p_VAE only (no exteroception: no L^e_VAE, contrastive, versatility)."""
    return dataclasses.replace(DreamWaQppLossCfg(), vae_e=None, contrastive=None, versatility=None)


def gaussian_policy_kl(mu0: Tensor, sigma0: Tensor, mu1: Tensor, sigma1: Tensor) -> Tensor:
    """Mean over the batch of KL(N(mu0, sigma0) || N(mu1, sigma1)) summed over action dims (rsl_rl's adaptive-lr KL).

    [N, A] x4 -> 0-d. Exact for diagonal Gaussians, unlike the log-ratio estimate of ClipPPOLoss' ``kl_approx``.
    """
    kl = torch.log(sigma1 / sigma0) + (sigma0.pow(2) + (mu0 - mu1).pow(2)) / (2.0 * sigma1.pow(2)) - 0.5
    return kl.sum(-1).mean()


class AuxLoss(Protocol):
    """An auxiliary term: its TensorDict keys and its losses from a key -> tensor getter (the fused update's path)."""

    tensor_keys: Any

    def terms(self, get: Callable[[NestedKey], Tensor]) -> dict[str, Tensor]: ...

    def __call__(self, tensordict: TensorDictBase) -> TensorDictBase: ...


def sum_losses(td_out: TensorDictBase | Mapping[str, Tensor]) -> Tensor:
    """Σ of the ``loss_*`` entries of a loss output (the scalar to back-propagate)."""
    terms = [v for k, v in td_out.items() if isinstance(k, str) and k.startswith("loss_")]
    if not terms:
        raise ValueError(f"no loss_* entry in {list(td_out.keys())}")
    return torch.stack(terms).sum()


class DreamWaQppLoss(LossModule):
    """L = L_PPO + L_est + L^p_VAE + L^e_VAE + L_contrastive − J (DreamWaQ++ Eq. 1, 6, 8, 9, 12, 14), weighted.

    L_PPO is TorchRL's ``ClipPPOLoss`` with an asymmetric actor-critic (actor on observations and latents, critic on
    ``privileged`` + ``height_scan``); the other terms are the auxiliary losses of this package, each on its own
    weight and switch (:class:`DreamWaQppLossCfg`).

    Output: ClipPPOLoss's entries (``loss_objective``, ``loss_critic``, ``loss_entropy``, ``entropy``,
    ``clip_fraction``, ``kl_approx``, ...), ``loss_estimation``, ``loss_vae_p``, ``loss_vae_e``,
    ``loss_contrastive``, ``loss_versatility`` (each present only when enabled), their diagnostics (``beta_p``,
    ``beta_e``, ``kl_p_min``/``kl_p_max``, ``decoder_wz_norm_p``, ...) and ``p_boot``. Minimise :func:`sum_losses`.

    The recipe: builds the value estimator on :attr:`ppo` (``loss.ppo.make_value_estimator(...)``) and writes
    ``advantage``/``value_target`` before the epochs; once per iteration calls :meth:`end_of_iteration` with the
    mean ``recon_p``/``recon_e`` of the iteration and the m envs' returns (β schedules, AdaBoot).

    Args:
        actor: ``ProbabilisticActor`` over the PolicyModule. Its first module (``actor[0]`` unless ``latent_module``
            is given) must write the latent keys read by the auxiliary losses (defaults: ``v_hat``, ``mu_p``,
            ``sigma_p``, ``o_next_hat``, ``z_pe``, ``mu_pe``, ``sigma_pe``, ``h_hat``) and read the stored noise.
        critic: ``ValueOperator`` over ``privileged`` + ``height_scan``.
        cfg: weights and switches.
        latent_module: the TensorDictModule of ``actor`` whose ``out_keys`` are reused (hooked during the PPO call).
        height_encoder: g_θh of the contrastive loss (``dwqpp.modules.fusion.HeightEncoder``); required if contrastive
            is on. With ``detach_anchor`` (default) it is a fixed target; see :class:`ContrastiveLossCfg`.
        proprio_decoder: decoder of õ_{t+1}, for the ``decoder_wz_norm_p`` diagnostic (optional).
        height_decoder: decoder of h̃_t, for ``decoder_wz_norm_e`` (optional).
        generator: source of z^rand (contrastive); required if contrastive is on.
    """

    latent_module: TensorDictModuleBase

    def __init__(
        self,
        actor: ProbabilisticTensorDictSequential,
        critic: TensorDictModuleBase,
        cfg: DreamWaQppLossCfg | None = None,
        *,
        latent_module: TensorDictModuleBase | None = None,
        height_encoder: nn.Module | None = None,
        proprio_decoder: nn.Module | None = None,
        height_decoder: nn.Module | None = None,
        generator: torch.Generator | None = None,
    ) -> None:
        super().__init__()
        self.cfg = c = cfg if cfg is not None else DreamWaQppLossCfg()
        self.ppo = ClipPPOLoss(
            actor,
            critic,  # pyright: ignore[reportArgumentType]
            clip_epsilon=c.ppo.clip_epsilon,
            entropy_coeff=c.ppo.entropy_coeff,
            critic_coeff=c.ppo.critic_coeff,
            loss_critic_type=c.ppo.loss_critic_type,
            clip_value=c.ppo.clip_value,
            normalize_advantage=c.ppo.normalize_advantage,
        )
        latent = latent_module if latent_module is not None else actor[0]
        object.__setattr__(self, "latent_module", latent)  # unregistered
        self.adaboot = AdaBoot(c.adaboot)
        self.estimation = EstimationLoss(c.estimation) if c.estimation is not None else None
        self.vae_p = BetaVAELoss(c.vae_p, suffix="p", decoder=proprio_decoder) if c.vae_p is not None else None
        self.vae_e = None
        if c.vae_e is not None:
            self.vae_e = BetaVAELoss(c.vae_e, suffix="e", decoder=height_decoder)
            self.vae_e.set_keys(x_hat=keys.H_HAT, x=keys.HEIGHT_SCAN, mu=keys.MU_PE, sigma=keys.SIGMA_PE)
        self.contrastive = None
        if c.contrastive is not None:
            if height_encoder is None or generator is None:
                raise ValueError("the contrastive loss needs height_encoder (g_θh) and generator (z^rand)")
            self.contrastive = ContrastiveLoss(c.contrastive, height_encoder=height_encoder, generator=generator)
        self.versatility = VersatilityLoss(c.versatility) if c.versatility is not None else None

    @property
    def aux_losses(self) -> tuple[AuxLoss, ...]:
        """The enabled auxiliary terms, in output order."""
        terms = (self.estimation, self.vae_p, self.vae_e, self.contrastive, self.versatility)
        return tuple(t for t in terms if t is not None)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """PPO on the minibatch [N] plus every enabled auxiliary term, reusing the actor's latent outputs."""
        latent_module = self.latent_module
        captured: list[TensorDictBase] = []

        def keep_first(module: nn.Module, args: tuple, out: TensorDictBase) -> None:
            if not captured:
                captured.append(out.select(*latent_module.out_keys))  # references: later writes cannot replace them

        handle = latent_module.register_forward_hook(keep_first)
        try:
            td_out = self.ppo(tensordict)
        finally:
            handle.remove()
        if not captured:
            raise RuntimeError("the actor's latent module was not called by ClipPPOLoss: check `latent_module`")
        aux_td = tensordict.clone(False).update(captured[0])  # rollout keys (no grad) replaced by the live ones
        for term in self.aux_losses:
            td_out.update(term(aux_td))
        td_out.set("p_boot", self.adaboot.p_boot.detach().clone())
        live = captured[0]
        if keys.LOC in live.keys() and keys.SCALE in live.keys() and keys.LOC in tensordict.keys():
            td_out.set("kl_gauss", gaussian_policy_kl(tensordict[keys.LOC], tensordict[keys.SCALE],
                                                      live[keys.LOC].detach(), live[keys.SCALE].detach()))
        return td_out

    @torch.no_grad()
    def end_of_iteration(
        self,
        *,
        recon_p: Tensor | float | None = None,
        recon_e: Tensor | float | None = None,
        returns: Tensor | None = None,
    ) -> dict[str, float]:
        """Per-iteration schedules: β_p, β_e (Eq. 10-11) from the iteration's mean reconstruction losses and p_boot
        (Eq. 7) from the m envs' cumulative rewards. Arguments left ``None`` leave their schedule untouched."""
        if recon_p is not None and self.vae_p is not None:
            self.vae_p.step_beta(recon_p)
        if recon_e is not None and self.vae_e is not None:
            self.vae_e.step_beta(recon_e)
        if returns is not None:
            self.adaboot.update(returns)
        logs = {"p_boot": self.adaboot.p_boot.item()}
        for term in (self.vae_p, self.vae_e):
            if term is not None:
                logs[f"beta_{term.suffix}"] = term.beta.beta.item()
        return logs

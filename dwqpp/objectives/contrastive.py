"""Contrastive loss between the actor's latent and the encoded ground-truth heights (DreamWaQ++ Eq. 12)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.utils import NestedKey
from torch import Tensor, nn
from torchrl.objectives import LossModule

from dwqpp import keys

Hinge = Literal["elementwise", "distance"]


def sample_negative_anchor(like: Tensor, *, generator: torch.Generator) -> Tensor:
    """z^rand ~ U[-1, 1] with the shape, dtype and device of ``like`` (DreamWaQ++ Eq. 12 negative anchor)."""
    u = torch.rand(like.shape, generator=generator, device=generator.device, dtype=like.dtype)  # U[0, 1)
    return (2.0 * u - 1.0).to(like.device)


def contrastive_loss(
    z_pe: Tensor, z_pos: Tensor, z_rand: Tensor, *, lam: float, margin: float, hinge: Hinge = "elementwise"
) -> Tensor:
    """L = λ‖z^pe − g(h)‖² + (1−λ)‖max(0, m − (z^pe − z^rand))‖² (DreamWaQ++ Eq. 12). Returns [N].

    ``hinge="elementwise"`` is Eq. 12 as printed: the max is taken per latent dim of the difference vector, so the
    negative term is Σ_d max(0, m − z_d + r_d)². It is *not* a distance: it vanishes only when z_d ≥ r_d + m in every
    dim and its gradient always points towards +z_d, whatever the direction of z − r. With r_d ~ U[-1, 1] it is, in
    expectation, a one-sided push of every latent dim upwards (it stops only at z_d ≥ 1 + m); against the positive
    term at λ = 0.5 it settles each dim at a fixed offset above the anchor (+0.54 for m = 1, from
    z − a = E[max(0, m − z + r)] = (2 − z)²/4 at a = 0), which carries no information about the input. It is kept as
    the default because it is what the paper prints; treat it as a bias on z^pe rather than a separation.

    ``hinge="distance"`` is the usual contrastive hinge (Hadsell et al. 2006) on the Euclidean distance,
    (1−λ)·max(0, m·√Z − ‖z^pe − z^rand‖₂)², i.e. Z·max(0, m − d)² with d = ‖z^pe − z^rand‖₂ / √Z the RMS distance: the
    margin m is on the per-dim scale of U[-1, 1] (a plain margin of 1 would never be active in 64 dims, where
    ‖z^rand‖₂ ≈ 4.6), and the factor Z keeps the term on the scale of the positive ‖·‖². It pushes z^pe away from
    the sampled negatives in any direction.

    Args:
        z_pe: multi-modal latent z^pe_t, [N, Z].
        z_pos: positive anchor g_θh(h_t), [N, Z] (detach it upstream to train only z^pe).
        z_rand: negative anchor z^rand_t ~ U[-1, 1], [N, Z].
        lam: λ ∈ [0, 1], weight of the positive term.
        margin: m > 0.
        hinge: "elementwise" (Eq. 12 as printed) or "distance".
    """
    pos = (z_pe - z_pos).pow(2).sum(-1)  # [N] ‖z^pe − g(h)‖²
    if hinge == "elementwise":
        neg = torch.relu(margin - (z_pe - z_rand)).pow(2).sum(-1)  # [N]
    elif hinge == "distance":
        d = (z_pe - z_rand).pow(2).sum(-1).clamp_min(1e-12).sqrt()  # [N] ‖z − r‖₂; clamp: finite grad at 0
        neg = torch.relu(margin * math.sqrt(z_pe.shape[-1]) - d).pow(2)  # [N]
    else:
        raise ValueError(f"hinge must be 'elementwise' or 'distance', got {hinge!r}")
    return lam * pos + (1.0 - lam) * neg


@dataclass(frozen=True, kw_only=True)
class ContrastiveLossCfg:
    """Contrastive loss (DreamWaQ++ Eq. 12). λ and m are not given by the paper (docs/reference.md, "Contrastive
    loss"): λ = 0.5 weighs attraction and repulsion equally, m = 1 is the half-width of the U[-1, 1] negatives.

    ``detach_anchor``: the paper's anchor is the critic's privileged latent, trained by the value loss; when g_θh is
    used by this loss only, detaching keeps it a fixed random embedding of h_t (a random-network target). Training g
    through the positive term instead admits the trivial solution g(h) = z^pe = const; the negative term acts on z^pe
    only and does not prevent it.
    """

    weight: float = 1.0  # multiplier of the term in the total loss
    lam: float = 0.5  # λ ∈ [0, 1], positive-pair weight
    margin: float = 1.0  # m > 0, negative-pair margin
    hinge: Hinge = "elementwise"  # Eq. 12 as printed; "distance": RMS-distance hinge (see contrastive_loss)
    detach_anchor: bool = True  # g_θh(h) is a target, not trained by this loss (see ContrastiveLossCfg)

    def __post_init__(self) -> None:
        if not self.weight >= 0.0:
            raise ValueError(f"weight must be >= 0, got {self.weight}")
        if not 0.0 <= self.lam <= 1.0:
            raise ValueError(f"lam (λ) must be in [0, 1], got {self.lam}")
        if not 0.0 < self.margin < math.inf:
            raise ValueError(f"margin (m) must be in (0, inf), got {self.margin}")
        if self.hinge not in ("elementwise", "distance"):
            raise ValueError(f"hinge must be 'elementwise' or 'distance', got {self.hinge!r}")


class ContrastiveLoss(LossModule):
    """TorchRL wrapper of :func:`contrastive_loss`; writes ``loss_contrastive``, ``contrastive_pos_dist`` and
    ``contrastive_neg_dist`` (RMS distances of z^pe to g(h) and to z^rand).

    Keys (``set_keys``): ``z_pe`` ("z_pe", [N, 64]) and ``height_scan`` ("height_scan", [N, 187]).

    Args:
        cfg: weight, λ, m, hinge.
        height_encoder: g_θh, [N, 187] -> [N, Z]. Registered here, so an optimizer over this loss's parameters
            trains it when ``detach_anchor`` is off (a module shared with the critic is deduplicated by
            ``parameters()``).
        generator: source of z^rand.
    """

    @dataclass
    class _AcceptedKeys:
        z_pe: NestedKey = keys.Z_PE
        height_scan: NestedKey = keys.HEIGHT_SCAN

    default_keys = _AcceptedKeys

    def __init__(
        self, cfg: ContrastiveLossCfg | None = None, *, height_encoder: nn.Module, generator: torch.Generator
    ) -> None:
        super().__init__()
        self.cfg = cfg if cfg is not None else ContrastiveLossCfg()
        self.height_encoder = height_encoder
        self.generator = generator

    def terms(self, get: Callable[[NestedKey], Tensor]) -> dict[str, Tensor]:
        """The weighted batch mean of :func:`contrastive_loss` and the two distances, reading the inputs with
        ``get(key)`` (a tensordict's ``get`` or a dict's ``__getitem__``: the fused update calls it on plain tensors).
        """
        c = self.cfg
        z_pe = get(self.tensor_keys.z_pe)  # [N, Z]  # pyright: ignore[reportAttributeAccessIssue]
        h = get(self.tensor_keys.height_scan)  # [N, 187]  # pyright: ignore[reportAttributeAccessIssue]
        with torch.set_grad_enabled(torch.is_grad_enabled() and not c.detach_anchor):
            z_pos = self.height_encoder(h)  # [N, Z]
        z_rand = sample_negative_anchor(z_pe, generator=self.generator)  # [N, Z]
        loss = contrastive_loss(z_pe, z_pos, z_rand, lam=c.lam, margin=c.margin, hinge=c.hinge).mean()
        with torch.no_grad():
            pos_dist = (z_pe - z_pos).pow(2).mean(-1).sqrt().mean()
            neg_dist = (z_pe - z_rand).pow(2).mean(-1).sqrt().mean()
        return {"loss_contrastive": c.weight * loss, "contrastive_pos_dist": pos_dist, "contrastive_neg_dist": neg_dist}

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Returns the weighted batch mean of :func:`contrastive_loss` and the two distances."""
        return TensorDict(self.terms(tensordict.get))

"""Multi-modal context encoder of DreamWaQ++ and the blind DreamWaQ encoder (DreamWaQ++ Sec. 3, Eq. 2-5, 8-9).

    z^p, v_hat, o_tilde_{t+1} = CENet(o^{p,H}_t)                          proprio_encoder.py
    z^e = W * maxpool(C(o^{e,K}_t))                                       point_encoder.py (Eq. 4)
    z^pe ~ N(.)(Mixer(LN z^p, LN z^e)),  h_tilde = f_h(z^pe)              fusion.py (Eq. 5, 9)

Variants (Sec. Ablation Study): ``"full"``; ``"no_memory"`` (the newest of the K scans only); ``"implicit_memory"``
(an LSTM over the K per-scan features instead of one merged cloud); ``"no_fusion"`` (z^pe = z^p ++ z^e, no
LayerNorm, no mixer; z^e is then stochastic itself so that z^pe keeps a posterior for Eq. 9, and ``eps_pe`` is
[N, z_e] instead of [N, z_pe]: see :attr:`ContextCfg.eps_pe_dim`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import torch
from torch import Tensor, nn

from dwqpp.modules.fusion import HeightDecoder, MultiModalMixer, concat_latents
from dwqpp.modules.memory_variants import ImplicitMemoryEncoder, newest_scan
from dwqpp.modules.point_encoder import CONFIDENCE_KINDS, PointEncoder
from dwqpp.modules.proprio_encoder import VELOCITY_INPUTS, ProprioEncoder
from dwqpp.modules.reparam import GaussianHead, sample_eps

VARIANTS = ("full", "no_memory", "implicit_memory", "no_fusion")


@dataclass(frozen=True, kw_only=True)
class ContextCfg:
    """Context encoder (DreamWaQ++ Sec. Exteroceptive/Proprioceptive Encoder, Multi-Modal Mixer); paper defaults."""

    history: int = 5  # H, proprio frames (100 ms at 50 Hz)
    proprio_dim: int = 45  # D
    velocity_dim: int = 3  # v_hat
    z_p: int = 32  # z^p size
    z_e: int = 32  # z^e size
    z_pe: int = 64  # z^pe size
    proprio_backbone: str = "mixer"  # "mixer" (DreamWaQ++) | "mlp" (DreamWaQ CENet)
    mixer_hidden: int = 256  # token-MLP width of the proprio mixer
    mixer_channel_hidden: int = 256  # channel-MLP width of the proprio mixer
    mixer_layers: int = 2  # hidden layers per token / channel MLP (both mixers)
    mixer_blocks: int = 1  # blocks in the proprio mixer
    proprio_mlp_hidden: tuple[int, ...] = (128, 64)  # "mlp" backbone widths
    velocity_hidden: int = 256  # velocity head FC width
    velocity_input: str = "mu"  # velocity head reads "mu" (mu_p) or "z" (sampled z^p; collapses under beta = 5)
    decoder_hidden: tuple[int, ...] = (64, 128)  # o_{t+1} decoder
    point_widths: tuple[int, ...] = (64, 128)  # PointNet psi^e: 3 -> 64 -> 128
    confidence: str = "point"  # "point" (Eq. 4) | "none" (plain max-pool)
    use_memory_age: bool = False  # per-point age as a 4th PointNet input
    memory_age_scale: float = 0.04  # age multiplier [1 / control step]
    memory_scans: int = 5  # K, scans in the memory (10 Hz scans, 0.5 s)
    memory_newest_first: bool = True  # memory layout: block 0 is the newest scan (Eq. 2, dwqpp.transforms.memory)
    implicit_hidden: int = 64  # LSTM size of the "implicit_memory" variant
    fusion_hidden: int = 256  # token-MLP width of the multi-modal mixer
    fusion_channel_hidden: int = 256  # channel-MLP width of the multi-modal mixer
    height_dim: int = 187  # G, height-scan points (17 x 11)
    height_decoder_hidden: tuple[int, ...] = (256, 256)
    height_encoder_hidden: tuple[int, ...] = (256, 128)
    variant: str = "full"  # "full" | "no_memory" | "implicit_memory" | "no_fusion"
    sigma_min: float = 0.0  # Eq. 5
    sigma_max: float = 5.0  # Eq. 5

    def __post_init__(self) -> None:
        for name in ("history", "proprio_dim", "velocity_dim", "z_p", "z_e", "z_pe", "mixer_hidden",
                     "mixer_channel_hidden", "mixer_layers", "mixer_blocks", "velocity_hidden", "memory_scans",
                     "implicit_hidden", "fusion_hidden", "fusion_channel_hidden", "height_dim"):  # fmt: skip
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        for name in ("proprio_mlp_hidden", "decoder_hidden", "point_widths", "height_decoder_hidden",
                     "height_encoder_hidden"):  # fmt: skip
            widths = getattr(self, name)
            if not isinstance(widths, tuple) or any(w < 1 for w in widths):
                raise ValueError(f"{name} must be a tuple of widths >= 1, got {widths!r}")
        for name in ("proprio_mlp_hidden", "point_widths"):
            if len(getattr(self, name)) == 0:
                raise ValueError(f"{name} must name at least one layer, got ()")
        if self.variant not in VARIANTS:
            raise ValueError(f"variant must be one of {VARIANTS}, got {self.variant!r}")
        if self.velocity_input not in VELOCITY_INPUTS:
            raise ValueError(f"velocity_input must be one of {VELOCITY_INPUTS}, got {self.velocity_input!r}")
        if self.proprio_backbone not in ("mixer", "mlp"):
            raise ValueError(f"proprio_backbone must be 'mixer' or 'mlp', got {self.proprio_backbone!r}")
        if self.confidence not in CONFIDENCE_KINDS:
            raise ValueError(f"confidence must be one of {CONFIDENCE_KINDS}, got {self.confidence!r}")
        if not 0.0 <= self.sigma_min < self.sigma_max:
            raise ValueError(f"need 0 <= sigma_min < sigma_max, got {self.sigma_min}, {self.sigma_max}")
        if self.variant == "no_fusion" and self.z_pe != self.z_p + self.z_e:
            raise ValueError(f"z_pe must be z_p + z_e = {self.z_p + self.z_e} for variant 'no_fusion', got {self.z_pe}")
        if self.variant != "no_fusion" and self.z_p != self.z_e:
            raise ValueError(f"z_p and z_e must match to be mixed as channels, got {self.z_p} and {self.z_e}")

    @property
    def eps_pe_dim(self) -> int:
        """Size of the ``eps_pe`` noise: z_pe, or z_e for ``"no_fusion"`` (its only extra stochastic layer)."""
        return self.z_e if self.variant == "no_fusion" else self.z_pe


def dreamwaq_cfg() -> ContextCfg:
    """Blind DreamWaQ baseline: CENet with the plain MLP backbone (128-64) of the original DreamWaQ."""
    return ContextCfg(proprio_backbone="mlp")


def cpu_context_cfg(variant: str = "full") -> ContextCfg:
    """CPU-training widths chosen with ``benchmarks/inference.py``: same latents and structure, cheaper MLPs.

    Proprio mixer 64 (tokens) / 16 (channels) with one hidden layer per MLP, fusion mixer 64 / 16, PointNet 3-16-32.
    Provisional figures (1 thread, shared 2-core machine, 6,144-sample minibatch in sub-batches of 1,024, K*P =
    5 x 32 points): forward + backward 0.98 s against 0.22 s for blind DreamWaQ (paper widths: 8.1 s); 0.41 s when
    the PointNet features are stored at rollout time (``extero_features``). Estimated iteration: 4.1x blind
    end-to-end, 2.2x with stored features (target <= 2.5x).
    """
    return replace(
        ContextCfg(variant=variant),
        mixer_hidden=64,
        mixer_channel_hidden=16,
        mixer_layers=1,
        fusion_hidden=64,
        fusion_channel_hidden=16,
        point_widths=(16, 32),
        height_decoder_hidden=(128,),
        height_encoder_hidden=(128,),
    )


class ContextOutput(NamedTuple):
    """Context encoder outputs; a field is ``None`` where the variant has no such output (blind: extero fields)."""

    z_p: Tensor  # [N, 32]
    mu_p: Tensor  # [N, 32]
    sigma_p: Tensor  # [N, 32]
    v_hat: Tensor  # [N, 3]
    o_next_hat: Tensor  # [N, 45]
    z_e: Tensor | None  # [N, 32]
    z_pe: Tensor | None  # [N, 64]
    mu_pe: Tensor | None  # [N, 64]
    sigma_pe: Tensor | None  # [N, 64]
    h_hat: Tensor | None  # [N, 187]
    eps_p: Tensor | None = None  # [N, 32] noise used for z^p (zeros when deterministic)
    eps_pe: Tensor | None = None  # [N, eps_pe_dim] noise used for z^pe
    extero_features: Tensor | None = None  # [N, F] pooled PointNet (or LSTM) features, before the z^e head


def _proprio_encoder(cfg: ContextCfg) -> ProprioEncoder:
    return ProprioEncoder(
        cfg.history, cfg.proprio_dim, cfg.z_p, backbone=cfg.proprio_backbone, token_hidden=cfg.mixer_hidden,
        channel_hidden=cfg.mixer_channel_hidden, mixer_layers=cfg.mixer_layers, mixer_blocks=cfg.mixer_blocks,
        mlp_hidden=cfg.proprio_mlp_hidden, velocity_hidden=cfg.velocity_hidden, decoder_hidden=cfg.decoder_hidden,
        velocity_dim=cfg.velocity_dim, sigma_min=cfg.sigma_min, sigma_max=cfg.sigma_max,
        velocity_input=cfg.velocity_input,
    )  # fmt: skip


class DreamWaQppEncoder(nn.Module):
    """(o^{p,H}_t, o^{e,K}_t) -> ContextOutput (DreamWaQ++ Eq. 2-5, 8-9).

    Args:
        cfg: :class:`ContextCfg`; ``cfg.variant`` picks the ablation.
    """

    def __init__(self, cfg: ContextCfg = ContextCfg()) -> None:
        super().__init__()
        self.cfg = cfg
        self.proprio = _proprio_encoder(cfg)
        self.points = PointEncoder(cfg.point_widths, cfg.confidence, cfg.use_memory_age, cfg.memory_age_scale)
        feat = cfg.point_widths[-1]
        self.implicit = None
        if cfg.variant == "implicit_memory":
            self.implicit = ImplicitMemoryEncoder(
                self.points, cfg.memory_scans, cfg.implicit_hidden, cfg.memory_newest_first
            )
            feat = cfg.implicit_hidden
        if cfg.variant == "no_fusion":
            self.extero_head: nn.Module = GaussianHead(feat, cfg.z_e, cfg.sigma_min, cfg.sigma_max)
            self.fusion = None
        else:
            self.extero_head = nn.Linear(feat, cfg.z_e)
            self.fusion = MultiModalMixer(cfg.z_p, cfg.z_pe, cfg.fusion_hidden, cfg.fusion_channel_hidden,
                                          cfg.mixer_layers, cfg.sigma_min, cfg.sigma_max)  # fmt: skip
        self.height_decoder = HeightDecoder(cfg.z_pe, cfg.height_dim, cfg.height_decoder_hidden)

    def encode_memory(self, points: Tensor, mask: Tensor, age: Tensor | None = None) -> Tensor:
        """Memory o^{e,K}_t [N, K*P, 3] -> pooled (or LSTM) features [N, F], per ``cfg.variant``."""
        if self.implicit is not None:
            return self.implicit(points, mask, age)
        if self.cfg.variant == "no_memory":
            points, mask, age = newest_scan(points, mask, age, self.cfg.memory_scans, self.cfg.memory_newest_first)
        return self.points(points, mask, age)

    def forward(
        self,
        proprio_history: Tensor,
        memory_points: Tensor | None,
        memory_mask: Tensor | None,
        memory_age: Tensor | None = None,
        eps_p: Tensor | None = None,
        eps_pe: Tensor | None = None,
        deterministic: bool = False,
        generator: torch.Generator | None = None,
        extero_features: Tensor | None = None,
    ) -> ContextOutput:
        """Encode proprioception and the exteroceptive memory.

        Args:
            proprio_history: o^{p,H}_t, [N, H, 45], newest last.
            memory_points: o^{e,K}_t, [N, K*P, 3] in the current body frame [m] (layout: memory_variants.py);
                may be ``None`` only when ``extero_features`` is given.
            memory_mask: [N, K*P] bool, True for valid points (``None`` likewise).
            memory_age: [N, K*P] control steps since each point was measured (read when ``cfg.use_memory_age``).
            eps_p: noise for z^p, [N, z_p]; drawn when ``None`` (the draw is returned in the output).
            eps_pe: noise for z^pe, [N, cfg.eps_pe_dim]; drawn when ``None``.
            deterministic: latents = means (deployment).
            generator: RNG for the noise drawn here.
            extero_features: pooled features [N, F] computed earlier (e.g. stored at rollout time, see
                ``benchmarks/inference.py``); when given, the PointNet is skipped and the memory is not read,
                so no gradient reaches the PointNet from this call.

        Returns:
            :class:`ContextOutput` with every field set.
        """
        p = self.proprio(proprio_history, eps_p, deterministic, generator)
        feat = extero_features
        if feat is None:
            if memory_points is None or memory_mask is None:
                raise ValueError("pass memory_points and memory_mask, or stored extero_features")
            feat = self.encode_memory(memory_points, memory_mask, memory_age)  # [N, F]
        if eps_pe is None or deterministic:
            eps_pe = sample_eps(feat, self.cfg.eps_pe_dim, deterministic, generator)  # [N, eps_pe_dim]
        if self.fusion is None:  # "no_fusion": z^pe = z^p ++ z^e
            z_e, mu_e, sigma_e = self.extero_head(feat, eps=eps_pe, deterministic=deterministic)  # [N, z_e] x 3
            z_pe, mu_pe, sigma_pe = concat_latents(p.z, p.mu, p.sigma, z_e, mu_e, sigma_e)  # [N, z_pe] x 3
        else:
            z_e = self.extero_head(feat)  # [N, z_e]
            z_pe, mu_pe, sigma_pe = self.fusion(p.z, z_e, eps=eps_pe, deterministic=deterministic)  # [N, z_pe] x 3
        h_hat = self.height_decoder(z_pe)  # [N, G]
        return ContextOutput(
            p.z, p.mu, p.sigma, p.v_hat, p.o_next_hat, z_e, z_pe, mu_pe, sigma_pe, h_hat, p.eps, eps_pe, feat
        )


class DreamWaQEncoder(nn.Module):
    """Blind DreamWaQ CENet: o^{p,H}_t -> ContextOutput with the exteroceptive fields ``None`` (DreamWaQ++ Eq. 5, 8).

    Args:
        cfg: :class:`ContextCfg`; only the proprioceptive fields are read (:func:`dreamwaq_cfg` for the original).
    """

    def __init__(self, cfg: ContextCfg = ContextCfg()) -> None:
        super().__init__()
        self.cfg = cfg
        self.proprio = _proprio_encoder(cfg)

    def forward(
        self,
        proprio_history: Tensor,
        eps_p: Tensor | None = None,
        deterministic: bool = False,
        generator: torch.Generator | None = None,
    ) -> ContextOutput:
        """proprio_history [N, H, 45] -> ContextOutput (z_e, z_pe, mu_pe, sigma_pe, h_hat, eps_pe are ``None``)."""
        p = self.proprio(proprio_history, eps_p, deterministic, generator)
        return ContextOutput(p.z, p.mu, p.sigma, p.v_hat, p.o_next_hat, None, None, None, None, None, p.eps, None)

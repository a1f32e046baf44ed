"""Proprioceptive encoder: CENet with an MLP-mixer (DreamWaQ++ Sec. Proprioceptive Encoder; DreamWaQ CENet).

o^{p,H}_t [N, H, D] -> z^p_t ~ N(mu_p, sigma_p) (Eq. 5), v_hat_t = f_v(z^p_t) (velocity head, trained by Eq. 6) and
o_tilde_{t+1} = f_dec(z^p_t, v_hat_t) (decoder, trained by Eq. 8).

Choices (paper silent):
- The history is fed as [N, D tokens, H channels] (features = tokens, frames = channels, as the paper says), one
  mixer block, flattened, then the Gaussian head. ``backbone="mlp"`` replaces the mixer by the plain MLP of the
  original DreamWaQ CENet (encoder 128-64, public DreamWaQ ports) for the blind baseline.
- The velocity head reads mu_p (``velocity_input="mu"``, default), FC 256 ELU -> 3. The paper says "z^p is used ...
  for body velocity estimation via an additional estimation layer"; reading the *sampled* z^p (``"z"``) collapses
  the estimator under beta = 5: the KL pushes sigma_p to 1, the sample is then noise, and v_hat fell to a constant
  (measured on an early blind checkpoint: v_hat_x 0.28-0.29 m/s whatever the true 0.36-0.71 m/s, KL 4e-4).
  The mean keeps the information at almost no KL cost (a small mean shift, amplified by the head), as in the
  original DreamWaQ CENet, whose velocity head is deterministic.
- The decoder reads [z^p, v_hat] as in DreamWaQ, without detaching v_hat; MLP 64-128 ELU (DreamWaQ ports).
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import Tensor, nn

from dwqpp.modules.mixer import Mixer
from dwqpp.modules.mlp import MLP
from dwqpp.modules.reparam import GaussianHead, sample_eps

VELOCITY_INPUTS = ("mu", "z")   # ProprioEncoder(velocity_input=...)


class ProprioOutput(NamedTuple):
    """Outputs of :class:`ProprioEncoder`; all [N, .]."""

    z: Tensor  # [N, Z] z^p (= mu when deterministic)
    mu: Tensor  # [N, Z]
    sigma: Tensor  # [N, Z], clamped to [sigma_min, sigma_max]
    v_hat: Tensor  # [N, 3] estimated body linear velocity (scaled like the training target)
    o_next_hat: Tensor  # [N, D] predicted o^p_{t+1}
    eps: Tensor  # [N, Z] noise used (zeros when deterministic)


class ProprioEncoder(nn.Module):
    """CENet: o^{p,H}_t [N, H, D] -> (z^p, mu, sigma, v_hat, o_tilde_{t+1}, eps) (DreamWaQ++ Eq. 5, 6, 8).

    Args:
        history: H, frames in the window (newest last).
        proprio_dim: D.
        latent_dim: size of z^p (paper: 32).
        backbone: ``"mixer"`` (DreamWaQ++) or ``"mlp"`` (DreamWaQ).
        token_hidden: mixer token-MLP width (paper: 256).
        channel_hidden: mixer channel-MLP width (paper: 256).
        mixer_layers: hidden layers per mixer MLP (paper: 2).
        mixer_blocks: number of mixer blocks.
        mlp_hidden: hidden widths of the ``"mlp"`` backbone.
        velocity_hidden: width of the velocity head (paper: 256).
        decoder_hidden: hidden widths of the o_{t+1} decoder.
        velocity_dim: size of v_hat (3).
        sigma_min: lower bound on sigma (Eq. 5).
        sigma_max: upper bound on sigma (Eq. 5).
        velocity_input: what the velocity head reads, ``"mu"`` (mu_p) or ``"z"`` (the sampled z^p).
    """

    def __init__(
        self,
        history: int = 5,
        proprio_dim: int = 45,
        latent_dim: int = 32,
        *,
        backbone: str = "mixer",
        token_hidden: int = 256,
        channel_hidden: int = 256,
        mixer_layers: int = 2,
        mixer_blocks: int = 1,
        mlp_hidden: tuple[int, ...] = (128, 64),
        velocity_hidden: int = 256,
        decoder_hidden: tuple[int, ...] = (64, 128),
        velocity_dim: int = 3,
        sigma_min: float = 0.0,
        sigma_max: float = 5.0,
        velocity_input: str = "mu",
    ) -> None:
        super().__init__()
        if velocity_input not in VELOCITY_INPUTS:
            raise ValueError(f"velocity_input must be one of {VELOCITY_INPUTS}, got {velocity_input!r}")
        self.velocity_input = velocity_input
        self.history, self.proprio_dim, self.latent_dim = history, proprio_dim, latent_dim
        self.backbone_kind = backbone
        if backbone == "mixer":
            self.backbone: nn.Module = Mixer(
                proprio_dim, history, token_hidden, channel_hidden, mixer_layers, mixer_blocks
            )
            feat = proprio_dim * history
        elif backbone == "mlp":
            self.backbone = MLP(proprio_dim * history, mlp_hidden[:-1], mlp_hidden[-1], out_act=nn.ELU())
            feat = mlp_hidden[-1]
        else:
            raise ValueError(f"backbone must be 'mixer' or 'mlp', got {backbone!r}")
        self.head = GaussianHead(feat, latent_dim, sigma_min, sigma_max)
        self.velocity_head = MLP(latent_dim, (velocity_hidden,), velocity_dim)
        self.decoder = MLP(latent_dim + velocity_dim, decoder_hidden, proprio_dim)

    def features(self, o_hist: Tensor) -> Tensor:
        """Backbone features of o^{p,H}_t [N, H, D] -> [N, F]."""
        if self.backbone_kind == "mixer":
            return self.backbone(o_hist.transpose(1, 2))  # tokens = D features, channels = H frames -> [N, D*H]
        return self.backbone(o_hist.flatten(1))  # [N, F]

    def forward(
        self,
        o_hist: Tensor,
        eps: Tensor | None = None,
        deterministic: bool = False,
        generator: torch.Generator | None = None,
    ) -> ProprioOutput:
        """Encode o^{p,H}_t.

        Args:
            o_hist: [N, H, D], newest frame last.
            eps: noise for z^p, [N, Z]; drawn (with ``generator``) when ``None`` and not deterministic.
            deterministic: z^p = mu_p.
            generator: RNG for eps.

        Returns:
            :class:`ProprioOutput`.
        """
        h = self.features(o_hist)  # [N, F]
        if eps is None or deterministic:
            eps = sample_eps(h, self.latent_dim, deterministic, generator)  # [N, Z]
        z, mu, sigma = self.head(h, eps=eps, deterministic=deterministic)  # [N, Z] x 3
        v_hat = self.velocity_head(mu if self.velocity_input == "mu" else z)  # [N, 3]
        o_next_hat = self.decoder(torch.cat([z, v_hat], dim=-1))  # [N, D]
        return ProprioOutput(z, mu, sigma, v_hat, o_next_hat, eps)

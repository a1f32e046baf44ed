"""Multi-modal mixer, height decoder and height encoder (DreamWaQ++ Sec. Multi-Modal Mixer, Eq. 5, 9, 12).

    z^pe ~ N(g_mu, g_sigma)(Mixer([LN_p(z^p), LN_e(z^e)]))      (Eq. 5; z^pe = f_mix(z^p ++ z^e), Eq. 9)
    h_tilde = f_h(z^pe)                                         (height decoder, trained by Eq. 9)
    g_theta_h(h)                                                (height encoder, positive anchor of Eq. 12)

Choices (paper silent): the two normalised 32-d latents are stacked as [N, 32 tokens, 2 channels] (features =
tokens, modalities = channels; the paper's "time frames as channels" has no time axis here), one mixer block,
flattened (64) and fed to the Gaussian head, so z^pe is 64-d. The "no latent fusion" ablation
(:func:`concat_latents`) concatenates z^p and z^e with no LayerNorm and no mixer. Decoder 256-256 ELU and encoder
256-128 ELU are not given by the paper.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from dwqpp.modules.mixer import Mixer
from dwqpp.modules.mlp import MLP
from dwqpp.modules.reparam import GaussianHead


class MultiModalMixer(nn.Module):
    """(z^p, z^e) -> (z^pe, mu_pe, sigma_pe) (DreamWaQ++ Sec. Multi-Modal Mixer, Eq. 5).

    Args:
        latent_dim: size of z^p and of z^e (both 32 in the paper; they must match to be stacked as channels).
        out_dim: size of z^pe (64).
        token_hidden: token-MLP width (paper: 256).
        channel_hidden: channel-MLP width (paper: 256).
        layers: hidden layers per MLP (paper: 2).
        sigma_min: lower bound on sigma (Eq. 5).
        sigma_max: upper bound on sigma (Eq. 5).
    """

    def __init__(
        self,
        latent_dim: int = 32,
        out_dim: int = 64,
        token_hidden: int = 256,
        channel_hidden: int = 256,
        layers: int = 2,
        sigma_min: float = 0.0,
        sigma_max: float = 5.0,
    ) -> None:
        super().__init__()
        self.norm_p = nn.LayerNorm(latent_dim)
        self.norm_e = nn.LayerNorm(latent_dim)
        self.mixer = Mixer(latent_dim, 2, token_hidden, channel_hidden, layers)
        self.head = GaussianHead(2 * latent_dim, out_dim, sigma_min, sigma_max)
        self.out_dim = out_dim

    def forward(
        self, z_p: Tensor, z_e: Tensor, eps: Tensor | None = None, deterministic: bool = False
    ) -> tuple[Tensor, Tensor, Tensor]:
        """z_p, z_e: [N, Z]; eps: [N, out_dim] -> (z^pe, mu_pe, sigma_pe), each [N, out_dim]."""
        x = torch.stack([self.norm_p(z_p), self.norm_e(z_e)], dim=-1)  # [N, Z tokens, 2 channels]
        return self.head(self.mixer(x), eps=eps, deterministic=deterministic)


def concat_latents(
    z_p: Tensor, mu_p: Tensor, sigma_p: Tensor, z_e: Tensor, mu_e: Tensor, sigma_e: Tensor
) -> tuple[Tensor, Tensor, Tensor]:
    """ "No latent fusion" ablation: z^pe = z^p ++ z^e (and the same for mu, sigma); all [N, Z] -> [N, 2Z]."""
    return torch.cat([z_p, z_e], -1), torch.cat([mu_p, mu_e], -1), torch.cat([sigma_p, sigma_e], -1)


class HeightDecoder(nn.Module):
    """h_tilde_t = f_h(z^pe_t): [N, Z] -> [N, G] (DreamWaQ++ Eq. 9 reconstruction target h_t)."""

    def __init__(self, latent_dim: int = 64, height_dim: int = 187, hidden: tuple[int, ...] = (256, 256)) -> None:
        super().__init__()
        self.net = MLP(latent_dim, hidden, height_dim)

    def forward(self, z_pe: Tensor) -> Tensor:
        """z_pe: [N, Z] -> h_tilde [N, G]."""
        return self.net(z_pe)


class HeightEncoder(nn.Module):
    """g_theta_h(h_t): [N, G] -> [N, Z] (DreamWaQ++ Eq. 12, positive anchor of the contrastive loss)."""

    def __init__(self, height_dim: int = 187, out_dim: int = 64, hidden: tuple[int, ...] = (256, 128)) -> None:
        super().__init__()
        self.net = MLP(height_dim, hidden, out_dim)

    def forward(self, h: Tensor) -> Tensor:
        """h: ground-truth height scan [N, G] [m] -> [N, Z]."""
        return self.net(h)

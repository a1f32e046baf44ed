"""MLP-mixer block (Tolstikhin 2021) of the DreamWaQ++ encoders (Sec. Proprioceptive Encoder, Multi-Modal Mixer).

The paper treats *features as tokens and time frames (or modalities) as channels*: the input is [N, T, C] with
T tokens (e.g. the 45 proprioceptive features) and C channels (e.g. the H = 5 frames). The token-mixing MLP mixes
across the T tokens for each channel, the channel-mixing MLP across the C channels for each token; both have two
hidden layers of 256 ELU units in the paper, with residual connections as in Tolstikhin 2021.

Choices (paper silent): no LayerNorm inside the block by default (``layer_norm=False``). Normalising over C = 5 frames
maps a feature that is constant over the window (gravity, command) to 0 and erases its level; the residual path
keeps the raw input. The fusion mixer applies its own LayerNorm to z^p and z^e before the block (paper).
Cost note: the channel MLP runs once per token, so its hidden width dominates the cost (T * h^2 MACs per sample for
the h x h layer); ``channel_hidden`` and ``layers`` are exposed for that reason (see ``benchmarks/inference.py``).
"""

from __future__ import annotations

from torch import Tensor, nn

from dwqpp.modules.mlp import MLP


class MixerBlock(nn.Module):
    """x + MLP_tok(x^T)^T, then + MLP_ch(.) (Tolstikhin 2021, Eq. 1), on [N, T tokens, C channels].

    Args:
        num_tokens: T.
        num_channels: C.
        token_hidden: hidden width of the token-mixing MLP (paper: 256).
        channel_hidden: hidden width of the channel-mixing MLP (paper: 256).
        layers: hidden layers per MLP (paper: 2).
        layer_norm: pre-norm over channels before each MLP (Tolstikhin 2021); off by default, see module docstring.
    """

    def __init__(
        self,
        num_tokens: int,
        num_channels: int,
        token_hidden: int = 256,
        channel_hidden: int = 256,
        layers: int = 2,
        layer_norm: bool = False,
    ) -> None:
        super().__init__()
        if layers < 1:
            raise ValueError(f"layers must be >= 1, got {layers}")
        self.token_mlp = MLP(num_tokens, (token_hidden,) * layers, num_tokens)
        self.channel_mlp = MLP(num_channels, (channel_hidden,) * layers, num_channels)
        self.norm_tok = nn.LayerNorm(num_channels) if layer_norm else nn.Identity()
        self.norm_ch = nn.LayerNorm(num_channels) if layer_norm else nn.Identity()

    def forward(self, x: Tensor) -> Tensor:
        """Mix tokens, then channels. x: [N, T, C] -> [N, T, C]."""
        x = x + self.token_mlp(self.norm_tok(x).transpose(1, 2)).transpose(1, 2)  # [N, T, C]
        return x + self.channel_mlp(self.norm_ch(x))  # [N, T, C]


class Mixer(nn.Module):
    """``blocks`` MixerBlocks, flattened: [N, T, C] -> [N, T*C] (token-major: element t*C + c)."""

    def __init__(
        self,
        num_tokens: int,
        num_channels: int,
        token_hidden: int = 256,
        channel_hidden: int = 256,
        layers: int = 2,
        blocks: int = 1,
        layer_norm: bool = False,
    ) -> None:
        super().__init__()
        if blocks < 1:
            raise ValueError(f"blocks must be >= 1, got {blocks}")
        self.blocks = nn.Sequential(
            *(
                MixerBlock(num_tokens, num_channels, token_hidden, channel_hidden, layers, layer_norm)
                for _ in range(blocks)
            )
        )
        self.out_dim = num_tokens * num_channels

    def forward(self, x: Tensor) -> Tensor:
        """x: [N, T, C] -> [N, T*C]."""
        return self.blocks(x).flatten(1)  # [N, T*C]

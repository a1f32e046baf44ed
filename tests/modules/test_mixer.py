"""Tests of dwqpp/modules/mixer.py (MLP-mixer, features as tokens, frames as channels)."""

from __future__ import annotations

import pytest
import torch

from dwqpp.modules.mixer import Mixer, MixerBlock


def test_mixer_shapes_and_flatten_order() -> None:
    torch.manual_seed(0)
    x = torch.randn(3, 45, 5)  # [N, tokens = features, channels = frames]
    block = MixerBlock(45, 5, token_hidden=16, channel_hidden=8)
    assert block(x).shape == (3, 45, 5)
    mixer = Mixer(45, 5, 16, 8, blocks=2)
    out = mixer(x)
    assert out.shape == (3, 225) and mixer.out_dim == 225
    torch.testing.assert_close(out, mixer.blocks(x).reshape(3, -1))


@pytest.mark.parametrize("layers", [1, 2])
def test_mixer_mixes_across_tokens_and_channels(layers: int) -> None:
    """Output (token 0, channel 0) depends on every token and every channel of the input, through the MLPs."""
    torch.manual_seed(0)
    block = MixerBlock(6, 4, token_hidden=8, channel_hidden=8, layers=layers)
    x = torch.randn(1, 6, 4, requires_grad=True)
    block(x)[0, 0, 0].backward()
    assert (x.grad[0].abs() > 0).all()  # [6 tokens, 4 channels], all reached


def test_mixer_block_is_per_sample() -> None:
    torch.manual_seed(0)
    block = MixerBlock(5, 3, 8, 8, layer_norm=True)
    x = torch.randn(4, 5, 3)
    torch.testing.assert_close(block(x)[1:2], block(x[1:2]))


def test_mixer_rejects_zero_layers() -> None:
    with pytest.raises(ValueError, match="layers"):
        MixerBlock(4, 2, layers=0)

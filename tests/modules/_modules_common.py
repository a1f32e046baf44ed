"""Shared test helpers for tests/modules (tiny configs and batches); not a test file."""

from __future__ import annotations

import torch
from torch import Tensor

from dwqpp.modules import ContextCfg

K, P = 5, 8  # scans in the memory, points per scan


def tiny(variant: str = "full", **kw: object) -> ContextCfg:
    """Paper latent sizes, tiny hidden widths (fast tests)."""
    return ContextCfg(
        variant=variant, mixer_hidden=16, mixer_channel_hidden=8, velocity_hidden=16, decoder_hidden=(16,),
        point_widths=(8, 16), fusion_hidden=16, fusion_channel_hidden=8, height_decoder_hidden=(16,),
        height_encoder_hidden=(16,), implicit_hidden=8, memory_scans=K, **kw,
    )  # fmt: skip


def batch(n: int = 6, seed: int = 0) -> dict[str, Tensor]:
    g = torch.Generator().manual_seed(seed)
    return {
        "proprio_history": torch.randn(n, 5, 45, generator=g),
        "memory_points": torch.randn(n, K * P, 3, generator=g),
        "memory_mask": torch.rand(n, K * P, generator=g) < 0.8,
    }

"""Latent-analysis helpers on cases with a known answer."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pytest
import torch
from torch import nn

from dwqpp.evaluation.latent import (
    alive_samples,
    cross_correlation,
    embed_pacmap,
    gait_statistics,
    modulation_dims,
    scaled_latents,
)


def test_cross_correlation_hand_case() -> None:
    x = torch.tensor([[0.0], [1.0], [2.0], [3.0]])
    alt = torch.tensor([[1.0], [-1.0], [1.0], [-1.0]])
    c = cross_correlation(torch.cat([x, -x], 1), torch.cat([2 * x + 1, alt], 1))
    # feature 0 vs 2x+1: +1; feature 1 (-x) vs 2x+1: -1; the alternating feature is uncorrelated with the ramp
    assert torch.allclose(c[:, 0], torch.tensor([1.0, -1.0]), atol=1e-5)
    assert c[:, 1].abs().max() < 0.5


def test_alive_samples_stop_at_the_fall() -> None:
    x = torch.arange(6.0).reshape(3, 2, 1)                  # [T=3, N=2, 1]
    term = torch.tensor([[False, False], [False, True], [False, False]])
    assert alive_samples(x, term).flatten().tolist() == [0.0, 1.0, 2.0, 4.0]


class Out(NamedTuple):
    z_pe: torch.Tensor


class Enc(nn.Module):
    def forward(self, x: torch.Tensor) -> Out:
        return Out(x.clone())


def test_scaled_latents_scales_only_the_chosen_dims_and_only_inside_the_block() -> None:
    enc, x = Enc(), torch.ones(2, 6)
    with scaled_latents(enc, [1, 4], 3.0):
        z = enc(x).z_pe
    assert z[0].tolist() == [1, 3, 1, 1, 3, 1] and enc(x).z_pe.eq(1).all()


def test_gait_statistics_hand_case() -> None:
    # one foot pattern repeated on the 4 feet: contact 2 steps, swing 2 steps at 5 cm -> 1 touchdown per 4 steps
    pattern = torch.tensor([True, True, False, False] * 5)                         # [T=20]
    contact = pattern[:, None, None].expand(20, 1, 4)
    foot_h = torch.where(contact, torch.zeros(()), torch.full((), 0.05))
    g = gait_statistics(foot_h, contact, torch.zeros(20, 1, dtype=torch.bool), dt=0.02)
    assert g["swing_height_m"] == pytest.approx(0.05)
    # touchdowns (swing -> contact) at t = 4, 8, 12, 16: 4 per foot in 20 x 0.02 = 0.4 s -> 10 Hz
    assert g["gait_frequency_hz"] == pytest.approx(10.0)


def test_modulation_dims_pick_the_widest_extero_dims() -> None:
    z = torch.zeros(100, 64)
    z[:, 40] = torch.randn(100) * 5
    z[:, 3] = torch.randn(100) * 50                                              # proprio half: ignored
    assert modulation_dims(z, k=1) == [40]


def test_pacmap_embedding_separates_two_clusters() -> None:
    pytest.importorskip("pacmap")
    rng = np.random.default_rng(0)
    groups = {"a": rng.normal(0, 1, (150, 8)), "b": rng.normal(8, 1, (150, 8))}
    y = embed_pacmap(groups, seed=0)
    gap = np.linalg.norm(y["a"].mean(0) - y["b"].mean(0))
    spread = max(y["a"].std(0).max(), y["b"].std(0).max())
    assert y["a"].shape == (150, 2) and gap > 2 * spread

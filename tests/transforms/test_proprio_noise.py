"""Tests of dwqpp.transforms.proprio_noise (uniform proprioceptive noise, scaled by the layout)."""

from __future__ import annotations

import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from dwqpp.envs import layout
from dwqpp.transforms.proprio_noise import ProprioNoise, ProprioNoiseCfg, add_uniform_noise
from tests.contract import TransformContract


def test_amplitude_is_the_paper_table_times_the_layout_scales() -> None:
    a = torch.tensor(ProprioNoiseCfg().amplitude)
    assert a.shape == (layout.PROPRIO_DIM,)
    torch.testing.assert_close(a[layout.OMEGA], torch.full((3,), 0.2 * 0.25))        # 0.2 rad/s x 0.25
    torch.testing.assert_close(a[layout.GRAVITY], torch.full((3,), 0.05))
    torch.testing.assert_close(a[layout.JOINT_POS], torch.full((12,), 0.01))         # x 1.0
    torch.testing.assert_close(a[layout.JOINT_VEL], torch.full((12,), 1.5 * 0.05))   # 1.5 rad/s x 0.05
    assert not a[layout.COMMAND].any() and not a[layout.LAST_ACTION].any()


@settings(max_examples=15, deadline=None)
@given(n=st.integers(1, 6), seed=st.integers(0, 2**16))
def test_noise_is_bounded_by_the_amplitude(n: int, seed: int) -> None:
    g = torch.Generator().manual_seed(seed)
    o, a = torch.randn(n, 45, generator=g), torch.tensor(ProprioNoiseCfg().amplitude)
    eps = add_uniform_noise(o, a, generator=g) - o
    assert (eps.abs() <= a + 1e-6).all()


def test_noise_is_uniform() -> None:
    g = torch.Generator().manual_seed(0)
    a = torch.tensor(ProprioNoiseCfg().amplitude)
    eps = add_uniform_noise(torch.zeros(20000, 45), a, generator=g)
    on = a > 0
    torch.testing.assert_close(eps.std(0)[on], a[on] / math.sqrt(3), rtol=0.03, atol=0)  # std of U[-a, a]
    assert eps.mean(0).abs().max() < 0.02 * a.max()


def test_cfg_validation_and_custom_layout() -> None:
    with pytest.raises(ValueError, match="joint_vel"):
        ProprioNoiseCfg(joint_vel=-1.0)
    assert ProprioNoiseCfg(custom_amplitude=(0.1, 0.2), scale=2.0).amplitude == (0.2, 0.4)


class TestProprioNoiseContract(TransformContract):
    def make_transform(self, generator: torch.Generator) -> ProprioNoise:
        return ProprioNoise(generator=generator)

    def test_partial_reset_leaves_other_rows(self) -> None:
        pytest.skip("stateless: fresh noise every step, no per-robot state")

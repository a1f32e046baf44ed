"""Tests of dwqpp.transforms.point_noise (three exteroceptive noise levels for 30 / 50 / 20 % of the robots)."""

from __future__ import annotations

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from dwqpp.envs import layout
from dwqpp.transforms.point_noise import PointNoise, PointNoiseCfg, sample_noise_levels, sample_point_noise
from tests.contract import TransformContract, make_env

CFG = PointNoiseCfg()


def test_level_split_and_amplitude_ranges() -> None:
    g = torch.Generator().manual_seed(0)
    level, amp = sample_noise_levels(20000, CFG.levels, CFG.probabilities, generator=g, like=torch.zeros(1))
    share = torch.bincount(level, minlength=3).double() / level.numel()
    torch.testing.assert_close(share, torch.tensor([0.3, 0.5, 0.2], dtype=torch.float64), atol=0.015, rtol=0)
    for i, (lo, hi) in enumerate(CFG.levels):
        a = amp[level == i]
        assert a.min() >= lo and a.max() <= hi and a.min() < lo + 0.02 * (hi - lo) and a.max() > hi - 0.02 * (hi - lo)


@settings(max_examples=15, deadline=None)
@given(n=st.integers(1, 6), p=st.integers(1, 8), seed=st.integers(0, 2**16))
def test_point_noise_is_bounded_by_the_robot_amplitude(n: int, p: int, seed: int) -> None:
    g = torch.Generator().manual_seed(seed)
    amp = 0.3 * torch.rand(n, generator=g)
    eps = sample_point_noise(amp, p, generator=g)
    assert eps.shape == (n, p, 3) and (eps.abs() <= amp[:, None, None] + 1e-7).all()


def test_cfg_validation_names_the_field() -> None:
    with pytest.raises(ValueError, match="probabilities"):
        PointNoiseCfg(probabilities=(0.3, 0.5, 0.3))
    with pytest.raises(ValueError, match="levels"):
        PointNoiseCfg(levels=((0.1, 0.0), (0.0, 1.0), (0.0, 1.0)))


def test_noise_is_held_between_scans_and_masked_points_stay_zero() -> None:
    t = PointNoise(generator=torch.Generator().manual_seed(1))
    env = make_env(t, max_steps=10**6)
    td = env.reset()
    prev = None
    for _ in range(8):
        td = env.step(td.set("action", env.action_spec.rand())).get("next").exclude("reward", "done")
        mask, pts = td.get(layout.POINTS_MASK), td.get(layout.POINTS)
        assert not pts[~mask].any()
        if prev is not None:
            same = td.get(layout.SCAN_AGE) > 0                          # same scan as the previous step
            assert torch.equal(pts[same], prev[same])
        prev = pts
    assert (t.amplitude <= 0.3).all() and t.level.max() <= 2


class TestPointNoiseContract(TransformContract):
    def make_transform(self, generator: torch.Generator) -> PointNoise:
        return PointNoise(generator=generator)

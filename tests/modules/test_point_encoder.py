"""Tests of dwqpp/modules/point_encoder.py (DreamWaQ++ Eq. 4: PointNet + confidence filter + masked max-pool)."""

from __future__ import annotations

import math

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from torch import nn

from dwqpp.modules.point_encoder import PointEncoder, confidence_filter, masked_max_pool, masked_mean_std


def _cloud(n: int, m: int, seed: int, p_valid: float = 0.7) -> tuple[torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    return torch.randn(n, m, 3, generator=g), torch.rand(n, m, generator=g) < p_valid


def _encoder(confidence: str = "point", use_age: bool = False) -> PointEncoder:
    torch.manual_seed(0)
    enc = PointEncoder((16, 24), confidence, use_age=use_age)
    if enc.sigma is not None:  # move off the zero init so the statistics path is exercised
        for p in enc.sigma.parameters():
            nn.init.normal_(p)
    return enc


@settings(max_examples=20, deadline=None)
@given(n=st.integers(1, 4), m=st.integers(1, 40), seed=st.integers(0, 2**16), conf=st.sampled_from(["point", "none"]))
def test_permutation_invariance(n: int, m: int, seed: int, conf: str) -> None:
    pts, mask = _cloud(n, m, seed)
    perm = torch.randperm(m, generator=torch.Generator().manual_seed(seed + 1))
    enc = _encoder(conf)
    torch.testing.assert_close(enc(pts, mask), enc(pts[:, perm], mask[:, perm]), rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("garbage", [1e9, -1e9, math.inf, math.nan])
def test_masked_points_never_contribute(garbage: float) -> None:
    pts, mask = _cloud(3, 30, 0)
    enc = _encoder()
    ref = enc(pts, mask)
    ref.sum().backward()
    ref_grads = [p.grad.clone() for p in enc.parameters()]
    enc.zero_grad()
    dirty = torch.where(mask[..., None], pts, garbage)
    out = enc(dirty, mask)
    out.sum().backward()
    assert torch.equal(out, ref)
    for p, g in zip(enc.parameters(), ref_grads, strict=True):
        assert torch.isfinite(p.grad).all() and torch.equal(p.grad, g)


def test_masked_padding_and_duplication_change_nothing() -> None:
    """Invariance to the point count: extra masked points, or every valid point duplicated."""
    pts, mask = _cloud(4, 25, 1)
    enc = _encoder()
    ref = enc(pts, mask)
    pad = torch.full((4, 17, 3), 1e9)
    padded = enc(torch.cat([pts, pad], 1), torch.cat([mask, torch.zeros(4, 17, dtype=torch.bool)], 1))
    torch.testing.assert_close(padded, ref, rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(enc(pts.repeat(1, 2, 1), mask.repeat(1, 2)), ref, rtol=1e-5, atol=1e-6)


def test_all_masked_rows_give_zeros_and_finite_grads() -> None:
    pts, mask = _cloud(3, 10, 2)
    mask[1] = False
    pts[1] = math.nan
    enc = _encoder()
    out = enc(pts, mask)
    assert torch.equal(out[1], torch.zeros(enc.out_dim)) and torch.isfinite(out).all()
    out.sum().backward()
    assert all(torch.isfinite(p.grad).all() for p in enc.parameters())


def test_masked_max_pool_matches_a_loop() -> None:
    x, mask = torch.randn(3, 7, 4), torch.rand(3, 7) < 0.5
    mask[2] = False
    out = masked_max_pool(x, mask)
    for i in range(3):
        expected = x[i][mask[i]].max(0).values if mask[i].any() else torch.zeros(4)
        torch.testing.assert_close(out[i], expected)
    xp = x.abs()  # the nonnegative shortcut agrees with the general form
    torch.testing.assert_close(masked_max_pool(xp, mask, nonnegative=True), masked_max_pool(xp, mask))


def test_masked_mean_std_and_filter_values() -> None:
    x = torch.tensor([[[1.0], [3.0], [100.0]]])  # the third point is masked
    mean, std = masked_mean_std(x, torch.tensor([[True, True, False]]))
    torch.testing.assert_close(mean, torch.tensor([[[2.0]]]))  # (1 + 3) / 2
    torch.testing.assert_close(std, torch.tensor([[[1.0]]]), atol=1e-5, rtol=0)  # sqrt(((1-2)^2 + (3-2)^2) / 2)
    psi, sigma = torch.tensor([2.0, 2.0]), torch.tensor([0.0, 100.0])
    torch.testing.assert_close(confidence_filter(psi, sigma), torch.tensor([2.0, 0.0]))  # 2 * (1 - tanh(.))


def test_age_channel_is_read_only_when_enabled() -> None:
    pts, mask = _cloud(2, 12, 3, p_valid=1.0)
    enc = _encoder(use_age=True)
    age = torch.randint(0, 25, (2, 12))
    assert not torch.equal(enc(pts, mask, age), enc(pts, mask, age + 10))
    with pytest.raises(ValueError, match="use_age"):
        enc(pts, mask)
    plain = _encoder()
    assert torch.equal(plain(pts, mask, age), plain(pts, mask))


def _plane_with_outliers(n: int, m: int, g: torch.Generator) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Plane at height h ~ U(-0.3, 0.3) m (the target), 20 % of its points replaced by one outlier cluster.

    xy ~ U(-1, 1)^2 m, z = h + N(0, 1 cm); the cluster sits at a random xy, h +- U(0.4, 1.0) m (random sign, so
    neither max(z) nor min(z) is clean), spread N(0, 5 cm).
    """
    h = torch.rand(n, 1, generator=g) * 0.6 - 0.3  # [N, 1]
    xy = torch.rand(n, m, 2, generator=g) * 2 - 1
    pts = torch.cat([xy, (h + 0.01 * torch.randn(n, m, generator=g))[..., None]], -1)  # [N, M, 3]
    sign = torch.where(torch.rand(n, 1, generator=g) < 0.5, -1.0, 1.0)
    cz = h + sign * (0.4 + 0.6 * torch.rand(n, 1, generator=g))  # [N, 1]
    centre = torch.cat([torch.rand(n, 1, 2, generator=g) * 2 - 1, cz[..., None]], -1)  # [N, 1, 3]
    k = m // 5
    pts[:, :k] = centre + 0.05 * torch.randn(n, k, 3, generator=g)
    return pts, torch.ones(n, m, dtype=torch.bool), h


def _train_plane_regressor(confidence: str, steps: int = 300) -> float:
    """Train PointEncoder + Linear to regress h with injected outliers; returns the test RMSE [m]."""
    torch.manual_seed(0)
    enc, head = PointEncoder((32, 32), confidence), nn.Linear(32, 1)
    opt = torch.optim.Adam([*enc.parameters(), *head.parameters()], lr=3e-3)
    g = torch.Generator().manual_seed(100)
    for _ in range(steps):
        pts, mask, h = _plane_with_outliers(64, 64, g)
        loss = (head(enc(pts, mask)) - h).pow(2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    pts, mask, h = _plane_with_outliers(512, 64, torch.Generator().manual_seed(999))
    with torch.no_grad():
        return (head(enc(pts, mask)) - h).pow(2).mean().sqrt().item()


def test_confidence_filter_reduces_outlier_error() -> None:
    """Measured: same data, init seed and budget; the filtered encoder must be clearly better than max-pooling.

    Seeds 0-3 measured at development: plain 3.7-4.6 cm, filtered 0.9-1.0 cm RMSE (300 steps).
    """
    prev = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        rmse_plain = _train_plane_regressor("none")
        rmse_filtered = _train_plane_regressor("point")
    finally:
        torch.set_num_threads(prev)
    assert rmse_filtered < 0.5 * rmse_plain, (rmse_filtered, rmse_plain)

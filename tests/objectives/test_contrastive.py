from __future__ import annotations

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from tensordict import TensorDict
from torch import nn

from dwqpp.objectives.contrastive import (
    ContrastiveLoss,
    ContrastiveLossCfg,
    contrastive_loss,
    sample_negative_anchor,
)


def test_contrastive_loss_hand_computed() -> None:
    z, pos, neg = torch.tensor([[0.0, 0.0]]), torch.tensor([[1.0, 0.0]]), torch.tensor([[0.5, -0.5]])
    # positive: ||(0, 0) - (1, 0)||^2 = 1
    # elementwise hinge: m - (z - r) = 1 - (-0.5, 0.5) = (1.5, 0.5) -> 2.25 + 0.25 = 2.5; 0.5 * 1 + 0.5 * 2.5 = 1.75
    out = contrastive_loss(z, pos, neg, lam=0.5, margin=1.0)
    torch.testing.assert_close(out, torch.tensor([1.75]))
    # distance hinge: ||z - r|| = sqrt(0.25 + 0.25) = 0.70711, margin m * sqrt(Z) = 1.41421
    # -> (1.41421 - 0.70711)^2 = 0.5; 0.5 * 1 + 0.5 * 0.5 = 0.75
    out = contrastive_loss(z, pos, neg, lam=0.5, margin=1.0, hinge="distance")
    torch.testing.assert_close(out, torch.tensor([0.75]))


@settings(max_examples=30, deadline=None)
@given(n=st.integers(1, 5), z=st.integers(1, 8), seed=st.integers(0, 2**16), lam=st.floats(0.0, 1.0))
def test_contrastive_loss_properties(n: int, z: int, seed: int, lam: float) -> None:
    g = torch.Generator().manual_seed(seed)
    z_pe, pos = torch.randn(n, z, generator=g), torch.randn(n, z, generator=g)
    neg = sample_negative_anchor(z_pe, generator=g)
    assert neg.shape == z_pe.shape and bool((neg.abs() <= 1.0).all())
    for hinge in ("elementwise", "distance"):
        out = contrastive_loss(z_pe, pos, neg, lam=lam, margin=1.0, hinge=hinge)
        assert out.shape == (n,) and bool((out >= 0).all())
    # lambda = 1: pure attraction to the positive anchor
    torch.testing.assert_close(contrastive_loss(z_pe, pos, neg, lam=1.0, margin=1.0), (z_pe - pos).pow(2).sum(-1))
    # the printed (elementwise) hinge vanishes once z >= r + m in every dim, whatever the distance to r
    far = neg + 1.0
    torch.testing.assert_close(contrastive_loss(far, far, neg, lam=0.5, margin=1.0), torch.zeros(n))


def _optimise(hinge: str, lam: float, steps: int = 300) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Free z^pe [64, 8] pulled to fixed anchors; returns (z0, z, anchors)."""
    g = torch.Generator().manual_seed(0)
    anchors = 0.3 * torch.randn(64, 8, generator=g)
    z0 = anchors + torch.randn(64, 8, generator=g)
    z = z0.clone().requires_grad_(True)
    opt = torch.optim.SGD([z], lr=0.05)
    for _ in range(steps):
        neg = sample_negative_anchor(z, generator=g)
        loss = contrastive_loss(z, anchors, neg, lam=lam, margin=1.0, hinge=hinge).sum()  # per-sample step size
        opt.zero_grad()
        loss.backward()
        opt.step()
    return z0, z.detach(), anchors


def _rms(a: torch.Tensor, b: torch.Tensor) -> float:
    return (a - b).pow(2).mean(-1).sqrt().mean().item()


@pytest.mark.parametrize("hinge", ["elementwise", "distance"])
def test_contrastive_pulls_to_positive_and_pushes_from_negatives(hinge: str) -> None:
    negatives = sample_negative_anchor(torch.zeros(512, 64, 8), generator=torch.Generator().manual_seed(99))
    z0, z, anchors = _optimise(hinge, lam=0.5)
    _, z_attract, _ = _optimise(hinge, lam=1.0)  # control: no negative term
    # measured (seed 0): RMS distance to the positive anchor 1.00 -> 0.55 (elementwise) / 0.15 (distance); to held-out
    # negatives 0.80 / 0.71 against 0.64 with attraction alone
    assert _rms(z, anchors) < 0.7 * _rms(z0, anchors)
    assert _rms(z[None], negatives) > _rms(z_attract[None], negatives) + 0.05


def test_elementwise_hinge_is_an_upward_bias() -> None:
    # documented degeneracy of Eq. 12 as printed: with lam = 0.5, m = 1 every dim settles ~0.54 above its anchor
    # (z - a = E[max(0, 1 - z + r)], r ~ U[-1, 1]); the distance hinge has no preferred direction
    _, z, anchors = _optimise("elementwise", lam=0.5, steps=600)
    offset = (z - anchors).mean().item()
    assert 0.45 < offset < 0.62
    _, z, anchors = _optimise("distance", lam=0.5, steps=600)
    assert abs((z - anchors).mean().item()) < 0.1


def test_contrastive_module_detaches_anchor_and_is_reproducible() -> None:
    enc = nn.Linear(187, 8)
    z_pe = torch.randn(4, 8, requires_grad=True)
    td = TensorDict({"z_pe": z_pe, "height_scan": torch.randn(4, 187)}, [4])
    loss = ContrastiveLoss(height_encoder=enc, generator=torch.Generator().manual_seed(3))
    out = loss(td)
    out["loss_contrastive"].backward()
    assert z_pe.grad is not None and enc.weight.grad is None  # detach_anchor (default)
    assert {"contrastive_pos_dist", "contrastive_neg_dist"} <= set(out.keys())
    again = ContrastiveLoss(height_encoder=enc, generator=torch.Generator().manual_seed(3))(td)
    torch.testing.assert_close(again["loss_contrastive"], out["loss_contrastive"])
    trained = ContrastiveLoss(ContrastiveLossCfg(detach_anchor=False), height_encoder=enc,
                              generator=torch.Generator())  # fmt: skip
    trained(td)["loss_contrastive"].backward()
    assert enc.weight.grad is not None and any(p is enc.weight for p in trained.parameters())


def test_contrastive_cfg_validation() -> None:
    with pytest.raises(ValueError, match="lam"):
        ContrastiveLossCfg(lam=1.5)
    with pytest.raises(ValueError, match="margin"):
        ContrastiveLossCfg(margin=0.0)
    with pytest.raises(ValueError, match="hinge"):
        ContrastiveLossCfg(hinge="cosine")  # type: ignore[arg-type]  # invalid on purpose

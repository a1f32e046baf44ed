"""Tests of dwqpp/modules/context.py and the encoders it composes (DreamWaQ++ Eq. 2-5, 8-9, ablation variants)."""

from __future__ import annotations

from dataclasses import replace

import pytest
import torch
from _modules_common import K, P, batch, tiny
from torch import Tensor, nn

from dwqpp.modules import (
    VARIANTS,
    ContextCfg,
    ContextOutput,
    DreamWaQEncoder,
    DreamWaQppEncoder,
    HeightEncoder,
    ProprioEncoder,
    dreamwaq_cfg,
    newest_scan,
)


@pytest.mark.parametrize("variant", VARIANTS)
def test_shapes_and_reparam_identity(variant: str) -> None:
    torch.manual_seed(0)
    cfg = tiny(variant)
    enc = DreamWaQppEncoder(cfg)
    out = enc(**batch())
    shapes = {"z_p": 32, "mu_p": 32, "sigma_p": 32, "v_hat": 3, "o_next_hat": 45, "z_e": 32, "z_pe": 64,
              "mu_pe": 64, "sigma_pe": 64, "h_hat": 187, "eps_p": 32, "eps_pe": cfg.eps_pe_dim,
              "extero_features": cfg.implicit_hidden if variant == "implicit_memory" else 16}  # fmt: skip
    assert {k: v.shape for k, v in out._asdict().items()} == {k: (6, d) for k, d in shapes.items()}
    torch.testing.assert_close(out.z_p, out.mu_p + out.sigma_p * out.eps_p)
    if variant == "no_fusion":
        torch.testing.assert_close(out.z_pe, torch.cat([out.z_p, out.z_e], -1))
    else:
        torch.testing.assert_close(out.z_pe, out.mu_pe + out.sigma_pe * out.eps_pe)


@pytest.mark.parametrize("variant", VARIANTS)
def test_stored_noise_reproduces_latents_and_deterministic_gives_means(variant: str) -> None:
    torch.manual_seed(0)
    enc = DreamWaQppEncoder(tiny(variant))
    b = batch()
    first = enc(**b, generator=torch.Generator().manual_seed(3))  # rollout: noise drawn and returned
    again = enc(**b, eps_p=first.eps_p, eps_pe=first.eps_pe)  # PPO update: same noise, same z
    for a, c in zip(first, again, strict=True):
        assert torch.equal(a, c)
    det = enc(**b, deterministic=True)
    assert torch.equal(det.z_p, det.mu_p) and torch.equal(det.eps_p, torch.zeros_like(det.eps_p))
    if variant != "no_fusion":
        assert torch.equal(det.z_pe, det.mu_pe)


def test_stored_extero_features_skip_the_pointnet() -> None:
    torch.manual_seed(0)
    enc = DreamWaQppEncoder(tiny())
    b = batch()
    first = enc(**b)
    stored = first.extero_features.detach()
    again = enc(b["proprio_history"], None, None, eps_p=first.eps_p, eps_pe=first.eps_pe, extero_features=stored)
    for a, c in zip(first, again, strict=True):
        torch.testing.assert_close(a, c)
    with pytest.raises(ValueError, match="extero_features"):
        enc(b["proprio_history"], None, None)
    again.z_pe.sum().backward()
    assert all(p.grad is None for p in enc.points.parameters())
    assert all(p.grad is not None for p in enc.extero_head.parameters())


@pytest.mark.parametrize("scale", [1e6, -1e6])
@pytest.mark.parametrize("variant", ["full", "no_fusion"])
def test_sigma_bounds_and_finiteness_under_extreme_inputs(scale: float, variant: str) -> None:
    torch.manual_seed(0)
    enc = DreamWaQppEncoder(tiny(variant))
    b = batch()
    b["proprio_history"] = b["proprio_history"].sign() * scale
    b["memory_points"] = b["memory_points"].sign() * scale
    out = enc(**b)
    for name in ("sigma_p", "sigma_pe"):
        s = getattr(out, name)
        assert ((s >= 0.0) & (s <= 5.0)).all(), name
    assert all(torch.isfinite(t).all() for t in out)
    sum(t.sum() for t in out if t.requires_grad).backward()
    assert all(torch.isfinite(p.grad).all() for p in enc.parameters() if p.grad is not None)


def test_no_memory_reads_only_the_newest_scan() -> None:
    torch.manual_seed(0)
    enc = DreamWaQppEncoder(tiny("no_memory"))
    b = batch()
    ref = enc(**b, deterministic=True)
    old = b["memory_points"].clone()
    old[:, P:] = torch.randn(6, (K - 1) * P, 3)  # change every scan but the newest (block 0, newest first)
    assert torch.equal(enc(**{**b, "memory_points": old}, deterministic=True).z_e, ref.z_e)
    pts, mask, age = newest_scan(b["memory_points"], b["memory_mask"], None, K)
    assert torch.equal(pts, b["memory_points"][:, :P]) and torch.equal(mask, b["memory_mask"][:, :P]) and age is None
    pts_last, _, _ = newest_scan(b["memory_points"], b["memory_mask"], None, K, newest_first=False)
    assert torch.equal(pts_last, b["memory_points"][:, -P:])


def test_implicit_memory_depends_on_scan_order() -> None:
    """The LSTM sees the scans as a sequence: swapping two scans changes z^e (a merged max-pool would not)."""
    torch.manual_seed(0)
    b = batch()
    swapped = b["memory_points"].reshape(6, K, P, 3)[:, [1, 0, 2, 3, 4]].reshape(6, K * P, 3)
    smask = b["memory_mask"].reshape(6, K, P)[:, [1, 0, 2, 3, 4]].reshape(6, K * P)
    for variant, changes in (("implicit_memory", True), ("full", False)):
        enc = DreamWaQppEncoder(tiny(variant))
        z = enc(**b, deterministic=True).z_e
        z_sw = enc(b["proprio_history"], swapped, smask, deterministic=True).z_e
        assert (not torch.allclose(z, z_sw, atol=1e-6)) == changes, variant


def test_blind_encoder_and_mlp_backbone() -> None:
    torch.manual_seed(0)
    for cfg in (tiny(), dreamwaq_cfg()):
        out = DreamWaQEncoder(cfg)(batch()["proprio_history"])
        assert out.z_p.shape == (6, 32) and out.v_hat.shape == (6, 3) and out.o_next_hat.shape == (6, 45)
        assert out.z_e is None and out.z_pe is None and out.mu_pe is None and out.h_hat is None
    assert ProprioEncoder(backbone="mlp").backbone_kind == "mlp"


@pytest.mark.parametrize(
    ("kw", "match"),
    [({"variant": "bogus"}, "variant"), ({"z_e": 16}, "z_p and z_e"), ({"sigma_max": 0.0}, "sigma_min"),
     ({"history": 0}, "history"), ({"point_widths": ()}, "point_widths"), ({"confidence": "x"}, "confidence"),
     ({"variant": "no_fusion", "z_pe": 32}, "z_pe")],
)  # fmt: skip
def test_cfg_validation(kw: dict[str, object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        replace(ContextCfg(), **kw)


# --- gradient routing: which loss trains which parameters -------------------------------------------------------


def _groups(enc: DreamWaQppEncoder, h_enc: HeightEncoder) -> dict[str, list[nn.Parameter]]:
    pe = enc.proprio
    extero = [*enc.points.parameters()] + ([*enc.implicit.lstm.parameters()] if enc.implicit is not None else [])
    return {
        "proprio_backbone": [*pe.backbone.parameters(), *pe.head.mu.parameters()],
        "proprio_sigma": [*pe.head.log_sigma.parameters()],
        "velocity_head": [*pe.velocity_head.parameters()],
        "proprio_decoder": [*pe.decoder.parameters()],
        "extero": [*extero, *enc.extero_head.parameters()],
        "fusion": [*enc.fusion.parameters()] if enc.fusion is not None else [],
        "height_decoder": [*enc.height_decoder.parameters()],
        "height_encoder": [*h_enc.parameters()],
    }


ENCODER_ALL = {"proprio_backbone", "proprio_sigma", "extero", "fusion"}
TRAINED = {  # loss -> parameter groups it must reach (all others: no gradient at all)
    "estimation": {"proprio_backbone", "velocity_head"},  # Eq. 6; v_hat reads mu_p, so not sigma_p
    "vae_p": {"proprio_backbone", "proprio_sigma", "velocity_head", "proprio_decoder"},  # Eq. 8; decoder: [z^p, v_hat]
    "vae_e": ENCODER_ALL | {"height_decoder"},  # Eq. 9
    "contrastive": ENCODER_ALL | {"height_encoder"},  # Eq. 12: g_theta_h trains only here
}


def _loss(name: str, out: ContextOutput, h_enc: HeightEncoder, h: Tensor) -> Tensor:
    if name == "estimation":
        return out.v_hat.pow(2).mean()
    if name == "vae_p":
        return out.o_next_hat.pow(2).mean() + out.mu_p.pow(2).mean() + out.sigma_p.pow(2).mean()
    if name == "vae_e":
        return out.h_hat.pow(2).mean() + out.mu_pe.pow(2).mean() + out.sigma_pe.pow(2).mean()
    return (out.z_pe - h_enc(h)).pow(2).mean() + torch.relu(1.0 - (out.z_pe - torch.rand_like(out.z_pe))).mean()


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("loss", sorted(TRAINED))
def test_gradient_routing(variant: str, loss: str) -> None:
    torch.manual_seed(0)
    enc, h_enc = DreamWaQppEncoder(tiny(variant)), HeightEncoder(187, 64, (16,))
    _loss(loss, enc(**batch()), h_enc, torch.randn(6, 187)).backward()
    for group, params in _groups(enc, h_enc).items():
        for p in params:
            if group in TRAINED[loss]:
                assert p.grad is not None and p.grad.abs().sum() > 0, (group, p.shape)
            else:
                assert p.grad is None, (group, p.shape)


# --- velocity head input ---------------------------------------------------------------------------------------


def test_velocity_head_reads_the_mean_not_the_sample() -> None:
    """v_hat = f_v(mu_p) does not move with the latent noise; the literal f_v(z^p) does (the collapse under beta)."""
    torch.manual_seed(0)
    hist = torch.randn(6, 5, 45)
    for kind, moves in (("mu", False), ("z", True)):
        enc = ProprioEncoder(5, 45, 8, velocity_input=kind)
        a = enc(hist, eps=torch.zeros(6, 8))
        b = enc(hist, eps=torch.randn(6, 8))
        assert torch.equal(a.mu, b.mu)
        assert (not torch.allclose(a.v_hat, b.v_hat)) == moves, kind
    with pytest.raises(ValueError, match="velocity_input"):
        ProprioEncoder(5, 45, 8, velocity_input="sample")
    with pytest.raises(ValueError, match="velocity_input"):
        replace(ContextCfg(), velocity_input="sample")

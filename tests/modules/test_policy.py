"""Tests of dwqpp/modules/actor_critic.py and policy.py (actor, critic, AdaBoot selection, deployment export)."""

from __future__ import annotations

import io
import math

import pytest
import torch
from _modules_common import K, P, batch, tiny
from torch import Tensor

from dwqpp.modules import (
    Actor,
    ActorCriticCfg,
    Critic,
    DeployedPolicy,
    DreamWaQEncoder,
    DreamWaQppEncoder,
    PolicyModule,
    bootstrap_velocity,
)

AC = ActorCriticCfg(actor_hidden=(32, 16), critic_hidden=(32, 16), init_std=0.5)


def policy_inputs(n: int = 6, seed: int = 0) -> dict[str, Tensor]:
    g = torch.Generator().manual_seed(seed + 1)
    return {"proprio": torch.randn(n, 45, generator=g), **batch(n, seed), "v_true": torch.randn(n, 3, generator=g),
            "boot_mask": torch.rand(n, 1, generator=g) < 0.5}  # fmt: skip


def test_actor_and_critic_shapes() -> None:
    torch.manual_seed(0)
    actor = Actor(64, AC)
    loc = actor(torch.randn(4, 45), torch.randn(4, 3), torch.randn(4, 64))
    assert loc.shape == (4, 12) and actor.log_std.shape == (12,)
    torch.testing.assert_close(actor.scale(loc), torch.full((4, 12), 0.5))
    critic = Critic(30, 187, AC)
    assert critic(torch.randn(4, 30), torch.randn(4, 187)).shape == (4, 1)
    assert Critic(30, 0, AC)(torch.randn(4, 30)).shape == (4, 1)
    with pytest.raises(ValueError, match="height_scan"):
        critic(torch.randn(4, 30))
    assert [m.out_features for m in Actor(64).net if isinstance(m, torch.nn.Linear)] == [512, 256, 128, 12]


@pytest.mark.parametrize(("bound", "inside"), [("max_std", 0.1), ("min_std", 0.9)])
def test_actor_std_bounds(bound: str, inside: float) -> None:
    """max_std caps / min_std floors exp(log_std) per joint; joints inside the bound keep their std and gradient."""
    limit = {"max_std": 0.3, "min_std": 0.7}[bound]
    actor = Actor(8, ActorCriticCfg(actor_hidden=(16,), init_std=0.5, **{bound: limit}))
    with torch.no_grad():
        actor.log_std[:6] = math.log(inside)                               # inside the bound
    std = actor.scale(torch.zeros(2, 12))                                  # [2, 12]
    torch.testing.assert_close(std[:, :6], torch.full((2, 6), inside))
    torch.testing.assert_close(std[:, 6:], torch.full((2, 6), limit))
    std.sum().backward()
    assert (actor.log_std.grad[:6] != 0).all() and (actor.log_std.grad[6:] == 0).all()
    with pytest.raises(ValueError, match=bound):
        ActorCriticCfg(**{bound: -1.0})


def test_actor_std_bounds_off_and_both() -> None:
    torch.testing.assert_close(Actor(8, ActorCriticCfg(init_std=0.5)).scale(torch.zeros(1, 12)),
                               torch.full((1, 12), 0.5))                    # 0 = no bound
    both = Actor(8, ActorCriticCfg(actor_hidden=(16,), init_std=1.0, min_std=0.2, max_std=0.4))
    torch.testing.assert_close(both.scale(torch.zeros(1, 12)), torch.full((1, 12), 0.4))
    with pytest.raises(ValueError, match="min_std"):
        ActorCriticCfg(min_std=0.5, max_std=0.3)


def test_bootstrap_velocity_selects_per_row() -> None:
    v_hat, v_true = torch.ones(3, 3, requires_grad=True), torch.zeros(3, 3)
    v = bootstrap_velocity(v_hat, v_true, torch.tensor([[True], [False], [True]]))
    assert v[:, 0].tolist() == [1.0, 0.0, 1.0] and not v.requires_grad  # v_hat enters detached


@pytest.mark.parametrize("variant", ["full", "no_fusion"])
@pytest.mark.parametrize("boot", [True, False])
def test_ppo_loss_trains_actor_and_encoder_but_not_velocity_head_or_decoders(variant: str, boot: bool) -> None:
    torch.manual_seed(0)
    enc = DreamWaQppEncoder(tiny(variant))
    policy = PolicyModule(enc, Actor(64, AC))
    b = policy_inputs()
    b["boot_mask"] = torch.full((6, 1), boot)
    out = policy(**b)
    torch.distributions.Normal(out.loc, out.scale).log_prob(torch.randn(6, 12)).sum().backward()  # PPO surrogate
    reached = [*policy.actor.parameters(), *enc.proprio.backbone.parameters(), *enc.proprio.head.parameters(),
               *enc.points.parameters(), *enc.extero_head.parameters()]  # fmt: skip
    reached += [*enc.fusion.parameters()] if enc.fusion is not None else []
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in reached)
    untouched = [*enc.proprio.velocity_head.parameters(), *enc.proprio.decoder.parameters()]
    assert all(p.grad is None for p in [*untouched, *enc.height_decoder.parameters()])


def test_value_loss_trains_only_the_critic() -> None:
    torch.manual_seed(0)
    policy, critic = PolicyModule(DreamWaQppEncoder(tiny()), Actor(64, AC)), Critic(20, 187, AC)
    critic(torch.randn(6, 20), torch.randn(6, 187)).pow(2).mean().backward()
    assert all(p.grad is not None for p in critic.parameters())
    assert all(p.grad is None for p in policy.parameters())


def test_policy_outputs_and_noise_roundtrip() -> None:
    torch.manual_seed(0)
    policy = PolicyModule(DreamWaQppEncoder(tiny()), Actor(64, AC))
    b = policy_inputs()
    out = policy(**b, generator=torch.Generator().manual_seed(0))
    again = policy(**b, eps_p=out.eps_p, eps_pe=out.eps_pe)
    assert torch.equal(out.loc, again.loc) and out.loc.shape == (6, 12) and out.scale.shape == (6, 12)
    v = torch.where(b["boot_mask"], out.v_hat, b["v_true"])
    torch.testing.assert_close(out.loc, policy.actor(b["proprio"], v, out.z_pe))
    with torch.no_grad():
        feats = policy.encoder.encode_memory(b["memory_points"], b["memory_mask"])  # stored at rollout time
    stored = policy(**b, eps_p=out.eps_p, eps_pe=out.eps_pe, extero_features=feats)
    torch.testing.assert_close(stored.loc, out.loc)
    stored.loc.sum().backward()
    assert all(p.grad is None for p in policy.encoder.points.parameters())
    with pytest.raises(ValueError, match="latent_dim"):
        PolicyModule(DreamWaQppEncoder(tiny()), Actor(32, AC))


def test_blind_policy() -> None:
    torch.manual_seed(0)
    enc = DreamWaQEncoder(tiny())
    policy = PolicyModule(enc, Actor(32, AC))
    b = policy_inputs()
    out = policy(b["proprio"], b["proprio_history"], b["v_true"], torch.ones(6, 1, dtype=torch.bool))
    assert out.loc.shape == (6, 12) and out.z_p.shape == (6, 32)
    torch.distributions.Normal(out.loc, out.scale).log_prob(torch.zeros(6, 12)).sum().backward()
    assert all(p.grad is None for p in enc.proprio.velocity_head.parameters())
    deployed = DeployedPolicy(enc, policy.actor).eval()
    det = enc(b["proprio_history"], deterministic=True)
    torch.testing.assert_close(
        deployed(b["proprio"], b["proprio_history"]), policy.actor(b["proprio"], det.v_hat, det.z_p)
    )


@pytest.mark.parametrize("variant", ["full", "implicit_memory"])
def test_deployed_policy_traces_and_exports(variant: str) -> None:
    onnxruntime = pytest.importorskip("onnxruntime")
    torch.manual_seed(0)
    enc = DreamWaQppEncoder(tiny(variant))
    deployed = DeployedPolicy(enc, Actor(64, AC)).eval()
    b = policy_inputs(n=3)
    args = (b["proprio"], b["proprio_history"], b["memory_points"], b["memory_mask"])
    with torch.no_grad():
        ref = deployed(*args)
        det = enc(b["proprio_history"], b["memory_points"], b["memory_mask"], deterministic=True)
        torch.testing.assert_close(ref, deployed.actor(b["proprio"], det.v_hat, det.z_pe))
        traced = torch.jit.trace(deployed, args)
        other = policy_inputs(n=5, seed=7)  # another batch size and content through the traced graph
        other_args = (other["proprio"], other["proprio_history"], other["memory_points"], other["memory_mask"])
        torch.testing.assert_close(traced(*other_args), deployed(*other_args))
        n = torch.export.Dim("N", min=2)
        exported = torch.export.export(deployed, args, dynamic_shapes=tuple({0: n} for _ in args))
        torch.testing.assert_close(exported.module()(*other_args), deployed(*other_args))
        buf = io.BytesIO()
        names = ["proprio", "proprio_history", "memory_points", "memory_mask"]
        torch.onnx.export(deployed, args, buf, dynamo=False, input_names=names, output_names=["action"],
                          dynamic_axes={n: {0: "N"} for n in [*names, "action"]})  # fmt: skip
    sess = onnxruntime.InferenceSession(buf.getvalue(), providers=["CPUExecutionProvider"])
    feeds = {n: a.numpy() for n, a in zip(names, other_args, strict=True)}
    torch.testing.assert_close(torch.from_numpy(sess.run(None, feeds)[0]), deployed(*other_args), rtol=1e-4, atol=1e-5)
    assert other["memory_points"].shape[1] == K * P

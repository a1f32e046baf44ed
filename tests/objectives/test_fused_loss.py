"""The fused update's loss (objectives/fused_loss.py) against the TorchRL loss it replaces, on one fixed batch.

Eager fused: the same operations in the same order, so losses and gradients must be equal to float rounding (they
are bit-identical today; the tolerance is 1e-6). Compiled (inductor) fused: the kernels reassociate sums, so the
tolerance is 1e-5 relative on every loss and on every parameter's gradient norm-wise.
"""

from __future__ import annotations

import dataclasses

import pytest
import torch
from tensordict import TensorDict

from dwqpp.envs.observations import PRIVILEGED_DIM
from dwqpp.objectives.dreamwaqpp_loss import sum_losses
from dwqpp.objectives.fused_loss import FusedDreamWaQppLoss
from dwqpp.training.build import Agent, make_agent
from dwqpp.training.config import TrainCfg, blind

N, KP = 256, 80


def _agent(is_blind: bool) -> Agent:
    cfg = TrainCfg()
    agent = make_agent(blind(cfg) if is_blind else cfg, seed=0)
    agent.loss.adaboot.p_boot.fill_(0.5)          # both velocity sources in the batch
    agent.noise.scale = 1.0                        # stochastic latents, replayed from the stored noise
    return agent


def _batch(agent: Agent, cfg: TrainCfg) -> TensorDict:
    """A rollout-like batch [N]: observations, then the rollout policy's outputs, then GAE's keys."""
    g = torch.Generator().manual_seed(3)
    h = cfg.context.history
    td = TensorDict({
        "proprio": torch.randn(N, 45, generator=g),
        "proprio_history": torch.randn(N, h, 45, generator=g),
        "memory_points": torch.randn(N, KP, 3, generator=g),
        "memory_mask": torch.rand(N, KP, generator=g) > 0.1,
        "base_lin_vel": 0.5 * torch.randn(N, 3, generator=g),
        "privileged": torch.randn(N, PRIVILEGED_DIM, generator=g),
        "height_scan": -0.3 + 0.05 * torch.randn(N, cfg.env.height_scan.num_points, generator=g),
        ("next", "proprio"): torch.randn(N, 45, generator=g),
    }, [N])
    with torch.no_grad():
        agent.rollout_policy(td)
        td["action"] = td["loc"] + td["scale"] * torch.randn(N, 12, generator=g)  # an off-mean action: ratio != 1
        td["action_log_prob"] = td["action_log_prob"] + 0.1 * torch.randn(N, generator=g)
        td["advantage"] = torch.randn(N, 1, generator=g)
        td["state_value"] = torch.randn(N, 1, generator=g)
        td["value_target"] = td["state_value"] + 0.5 * torch.randn(N, 1, generator=g)
    return td


def _losses_and_grads(agent: Agent, fn) -> tuple[dict[str, float], list[torch.Tensor]]:
    params = [p for p in agent.loss.parameters() if p.requires_grad]
    gen = agent.loss.contrastive.generator if agent.loss.contrastive is not None else None
    state = gen.get_state() if gen is not None else None
    out = fn()
    if gen is not None:
        gen.set_state(state)                        # z_rand: the same draw for the next call
    grads = torch.autograd.grad(sum_losses(out), params, allow_unused=True)
    grads = [torch.zeros_like(p) if gr is None else gr for p, gr in zip(params, grads, strict=True)]
    return {k: float(v.detach()) for k, v in out.items()}, grads


def _compare(a: tuple, b: tuple, rtol: float) -> None:
    (la, ga), (lb, gb) = a, b
    shared = [k for k in la if k in lb]
    assert {"loss_objective", "loss_critic", "loss_entropy", "loss_estimation", "loss_vae_p", "kl_gauss"} <= set(shared)
    assert [k for k in lb if k not in la] == []                           # nothing the TorchRL loss does not write
    for k in shared:
        assert lb[k] == pytest.approx(la[k], rel=rtol, abs=1e-7), k
    for x, y in zip(ga, gb, strict=True):
        assert float((x - y).norm()) <= rtol * float(x.norm()) + 1e-9


@pytest.mark.parametrize("is_blind", [False, True], ids=["dreamwaqpp", "blind"])
def test_fused_loss_equals_the_torchrl_loss(is_blind: bool) -> None:
    agent = _agent(is_blind)
    cfg = blind(TrainCfg()) if is_blind else TrainCfg()
    td = _batch(agent, cfg)
    fused = FusedDreamWaQppLoss(agent.loss)
    data = fused.gather(td)
    rows = torch.randperm(N, generator=torch.Generator().manual_seed(4))[: N // 2]
    eager = _losses_and_grads(agent, lambda: agent.loss(td[rows]))
    fast = _losses_and_grads(agent, lambda: fused(data, rows))
    assert eager[0]["clip_fraction"] > 0                                   # the clip is exercised
    _compare(eager, fast, rtol=1e-6)
    assert not any(t.requires_grad for t in data.values())                 # gathered rollout tensors carry no graph


def test_compiled_fused_loss_matches_the_torchrl_loss() -> None:
    agent = _agent(False)
    td = _batch(agent, TrainCfg())
    fused = FusedDreamWaQppLoss(agent.loss, compile=True)
    data = fused.gather(td)
    eager = _losses_and_grads(agent, lambda: agent.loss(td))
    fast = _losses_and_grads(agent, lambda: fused(data))
    assert not fused.actor_net.failed and not fused.critic_net.failed     # it really ran compiled
    _compare(eager, fast, rtol=1e-5)
    with torch.no_grad():                                                 # no-grad calls run the eager modules
        assert fused(data)["loss_critic"].item() == pytest.approx(eager[0]["loss_critic"], rel=1e-6)


def test_gather_names_the_missing_key() -> None:
    agent = _agent(False)
    td = _batch(agent, TrainCfg()).exclude("advantage")
    with pytest.raises(KeyError, match="advantage"):
        FusedDreamWaQppLoss(agent.loss).gather(td)


def test_compile_needs_the_fused_update() -> None:
    from dwqpp.training.config import PPOCfg
    with pytest.raises(ValueError, match="fused"):
        dataclasses.replace(PPOCfg(), fused=False, compile=True)


def _cosine(a: list[torch.Tensor], b: list[torch.Tensor]) -> float:
    x, y = torch.cat([t.flatten() for t in a]), torch.cat([t.flatten() for t in b])
    return float(x @ y / (x.norm() * y.norm()))


@pytest.mark.parametrize("compile", [False, True], ids=["eager", "compiled"])
def test_bf16_update_matches_its_behaviour_and_stays_close_to_fp32(compile: bool) -> None:
    """bf16: after match_behaviour the first pass has ratio 1 (no clipping, Gaussian KL 0) on the recomputed
    log-probs; its losses and gradients stay within bf16 rounding of the fp32 update on the same data."""
    agent = _agent(False)
    td = _batch(agent, TrainCfg())
    fp32 = FusedDreamWaQppLoss(agent.loss)
    bf16 = FusedDreamWaQppLoss(agent.loss, compile=compile, precision="bf16")
    data = bf16.gather(td)
    stored = data["action_log_prob"].clone()
    bf16.match_behaviour(data, chunk=N)
    assert data["action_log_prob"].dtype == torch.float32 and data["loc"].dtype == torch.float32
    assert not torch.equal(data["action_log_prob"], stored)                # the rollout's numbers were replaced
    low = _losses_and_grads(agent, lambda: bf16(data))
    assert low[0]["clip_fraction"] == 0.0 and low[0]["kl_gauss"] == pytest.approx(0.0, abs=1e-9)
    if compile:
        assert not bf16.actor_net.failed and not bf16.critic_net.failed
    full = _losses_and_grads(agent, lambda: fp32(data))
    for k in ("loss_objective", "loss_critic", "loss_estimation", "loss_vae_p", "loss_vae_e"):
        assert low[0][k] == pytest.approx(full[0][k], rel=0.05, abs=1e-3), k
    assert _cosine(low[1], full[1]) > 0.99


def test_fp32_match_behaviour_is_a_no_op() -> None:
    agent = _agent(False)
    fused = FusedDreamWaQppLoss(agent.loss)
    data = fused.gather(_batch(agent, TrainCfg()))
    before = {k: v.clone() for k, v in data.items()}
    fused.match_behaviour(data, chunk=64)
    assert all(torch.equal(before[k], data[k]) for k in data)


def test_precision_is_validated() -> None:
    from dwqpp.training.config import PPOCfg
    with pytest.raises(ValueError, match="precision"):
        PPOCfg(precision="fp16")
    with pytest.raises(ValueError, match="fused"):
        PPOCfg(precision="bf16", fused=False)
    with pytest.raises(ValueError, match="precision"):
        FusedDreamWaQppLoss(_agent(False).loss, precision="fp16")

from __future__ import annotations

import dataclasses

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torchrl.modules import ProbabilisticActor, ValueOperator
from torchrl.modules.distributions import IndependentNormal

from dwqpp.modules.actor_critic import Actor, ActorCriticCfg, Critic
from dwqpp.modules.context import ContextCfg, DreamWaQEncoder, DreamWaQppEncoder
from dwqpp.modules.fusion import HeightEncoder
from dwqpp.modules.policy import PolicyModule
from dwqpp.objectives.dreamwaqpp_loss import DreamWaQppLoss, DreamWaQppLossCfg, dreamwaq_loss_cfg, sum_losses

N, H, D, KP, PRIV, G = 16, 5, 45, 40, 20, 187
TINY = ContextCfg(
    mixer_hidden=16, mixer_channel_hidden=8, mixer_layers=1, velocity_hidden=16, decoder_hidden=(16,),
    point_widths=(16, 16), fusion_hidden=16, fusion_channel_hidden=8, height_decoder_hidden=(16,),
)  # fmt: skip
AC = ActorCriticCfg(actor_hidden=(32,), critic_hidden=(32,))
LATENT_KEYS = ("loc", "scale", "v_hat", "z_p", "z_e", "z_pe", "mu_p", "sigma_p", "mu_pe", "sigma_pe", "o_next_hat",
               "h_hat", "eps_p", "eps_pe")  # fmt: skip  # PolicyOutput order
ALL_TERMS = ("loss_estimation", "loss_vae_p", "loss_vae_e", "loss_contrastive", "loss_versatility")


def _build(cfg: DreamWaQppLossCfg, blind: bool = False) -> tuple[DreamWaQppLoss, ProbabilisticActor, torch.nn.Module]:
    torch.manual_seed(0)  # test-only: network initialisation
    if blind:
        enc = DreamWaQEncoder(TINY)
        policy = PolicyModule(enc, Actor(TINY.z_p, AC))
        in_keys = ["proprio", "proprio_history", "base_lin_vel", "boot_mask", "eps_p"]
        out_keys = ["loc", "scale", "v_hat", "z_p", "mu_p", "sigma_p", "o_next_hat", "eps_p"]
        height_decoder = None
    else:
        enc = DreamWaQppEncoder(TINY)
        policy = PolicyModule(enc, Actor(TINY.z_pe, AC))
        in_keys = ["proprio", "proprio_history", "base_lin_vel", "boot_mask", "eps_p", "memory_points",
                   "memory_mask", "eps_pe"]  # fmt: skip
        out_keys = list(LATENT_KEYS)
        height_decoder = enc.height_decoder
    module = TensorDictModule(policy, in_keys=in_keys, out_keys=out_keys)
    actor = ProbabilisticActor(module, in_keys=["loc", "scale"], distribution_class=IndependentNormal,
                               return_log_prob=True)  # fmt: skip
    critic = ValueOperator(Critic(PRIV, G, AC), in_keys=["privileged", "height_scan"])
    loss = DreamWaQppLoss(
        actor, critic, cfg, height_encoder=HeightEncoder(G, TINY.z_pe, (16,)), proprio_decoder=enc.proprio.decoder,
        height_decoder=height_decoder, generator=torch.Generator().manual_seed(1),
    )  # fmt: skip
    return loss, actor, enc


def _rollout(actor: ProbabilisticActor) -> TensorDict:
    """A fake rollout batch [N] with every key the update reads; noise and boot mask stored as a collector would."""
    g = torch.Generator().manual_seed(2)
    td = TensorDict(
        {
            "proprio": torch.randn(N, D, generator=g),
            "proprio_history": torch.randn(N, H, D, generator=g),
            "memory_points": torch.randn(N, KP, 3, generator=g),
            "memory_mask": torch.rand(N, KP, generator=g) > 0.2,
            "base_lin_vel": torch.randn(N, 3, generator=g),
            "boot_mask": torch.rand(N, 1, generator=g) < 0.5,
            "eps_p": torch.randn(N, TINY.z_p, generator=g),
            "eps_pe": torch.randn(N, TINY.eps_pe_dim, generator=g),
            "privileged": torch.randn(N, PRIV, generator=g),
            "height_scan": -0.3 + 0.05 * torch.randn(N, G, generator=g),
            ("next", "proprio"): torch.randn(N, D, generator=g),
            "advantage": torch.randn(N, 1, generator=g),
            "value_target": torch.randn(N, 1, generator=g),
            "state_value": torch.randn(N, 1, generator=g),
        },
        [N],
    )
    with torch.no_grad():
        actor(td)  # writes action, action_log_prob and the latent keys (without graph), as in a rollout
    return td


def test_composed_loss_finite_backward_reaches_encoder_and_encoder_runs_once() -> None:
    loss, actor, enc = _build(DreamWaQppLossCfg())
    td = _rollout(actor)
    calls = []
    enc.register_forward_hook(lambda *_: calls.append(1))
    z_rollout = td["z_pe"]
    out = loss(td)
    assert len(calls) == 1  # one encoder pass per minibatch: the auxiliary terms reuse PPO's actor outputs
    losses = {k: v for k, v in out.items() if k.startswith("loss_")}
    assert set(ALL_TERMS) | {"loss_objective", "loss_critic", "loss_entropy"} <= set(losses)
    assert all(torch.isfinite(v) and v.shape == () for v in losses.values())
    for key in ("beta_p", "beta_e", "p_boot", "kl_p_min", "kl_p_max", "kl_e", "decoder_wz_norm_p",
                "decoder_wz_norm_e", "entropy_z", "contrastive_pos_dist", "estimation_rmse"):  # fmt: skip
        assert key in out.keys() and torch.isfinite(out[key])
    assert out["beta_p"].item() == 5.0 and out["p_boot"].item() == 0.0
    sum_losses(out).backward()
    # heads reached only through the auxiliary terms get gradients: the live tensors were used, not the rollout's
    for sub in (enc.proprio.decoder, enc.height_decoder, enc.proprio.velocity_head, enc.points, enc.fusion):
        grads = [p.grad for p in sub.parameters()]
        assert all(gr is not None and torch.isfinite(gr).all() for gr in grads)
        assert any(gr.abs().sum() > 0 for gr in grads)
    # TorchRL 0.14: ClipPPOLoss works on a shallow copy, the caller's tensordict keeps the rollout's tensors
    assert td["z_pe"] is z_rollout and not z_rollout.requires_grad and "loss_objective" not in td.keys()


def test_stored_noise_replays_the_rollout_policy() -> None:
    loss, actor, _ = _build(DreamWaQppLossCfg())
    out = loss(_rollout(actor))
    # same parameters + stored eps_p, eps_pe, boot_mask -> same z, v and log-prob: the PPO ratio is exactly 1
    assert out["mean_ratio"].item() == pytest.approx(1.0, abs=1e-5)
    assert out["kl_approx"].abs().item() < 1e-5


@pytest.mark.parametrize("term", ["estimation", "vae_p", "vae_e", "contrastive", "versatility"])
def test_each_switch_removes_its_term(term: str) -> None:
    key = {"estimation": "loss_estimation", "vae_p": "loss_vae_p", "vae_e": "loss_vae_e",
           "contrastive": "loss_contrastive", "versatility": "loss_versatility"}[term]  # fmt: skip
    loss, actor, enc = _build(dataclasses.replace(DreamWaQppLossCfg(), **{term: None}))
    out = loss(_rollout(actor))
    present = {k for k in out.keys() if k.startswith("loss_")}
    assert key not in present and set(ALL_TERMS) - {key} <= present
    if term == "vae_p":  # the o_{t+1} decoder is trained by L^p_VAE only
        sum_losses(out).backward()
        assert all(p.grad is None for p in enc.proprio.decoder.parameters())


def test_blind_dreamwaq_loss() -> None:
    loss, actor, enc = _build(dreamwaq_loss_cfg(), blind=True)
    out = loss(_rollout(actor))
    present = {k for k in out.keys() if k.startswith("loss_")}
    assert present == {"loss_objective", "loss_critic", "loss_entropy", "loss_estimation", "loss_vae_p"}
    sum_losses(out).backward()
    assert all(p.grad is not None for p in enc.proprio.decoder.parameters())


def test_end_of_iteration_steps_schedules_and_state_dict_resumes() -> None:
    loss, actor, _ = _build(DreamWaQppLossCfg())
    logs = loss.end_of_iteration(recon_p=1.0, recon_e=1.0, returns=torch.tensor([10.0, 11.0, 9.0]))
    assert logs["beta_p"] == 5.0  # fixed (paper) by default
    assert logs["beta_e"] == pytest.approx(0.1)  # L^e far above tau: clipped to beta_min
    assert 0.9 < logs["p_boot"] < 1.0  # CV = 1 / 10 -> 1 - tanh(0.1) = 0.90033
    resumed, _, _ = _build(DreamWaQppLossCfg())
    resumed.load_state_dict(loss.state_dict())
    out = resumed(_rollout(actor))
    assert out["beta_e"].item() == pytest.approx(0.1) and out["p_boot"].item() == pytest.approx(logs["p_boot"])


def test_contrastive_requires_generator_and_height_encoder() -> None:
    _, actor, _ = _build(DreamWaQppLossCfg())
    critic = ValueOperator(Critic(PRIV, G, AC), in_keys=["privileged", "height_scan"])
    with pytest.raises(ValueError, match="height_encoder"):
        DreamWaQppLoss(actor, critic, DreamWaQppLossCfg())

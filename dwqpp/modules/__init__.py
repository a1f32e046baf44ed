"""Networks of DreamWaQ++ (Sec. 3): plain ``nn.Module``s, tensors in and tensors out, no TensorDict inside."""

from dwqpp.modules.actor_critic import Actor, ActorCriticCfg, Critic
from dwqpp.modules.context import (
    VARIANTS,
    ContextCfg,
    ContextOutput,
    DreamWaQEncoder,
    DreamWaQppEncoder,
    cpu_context_cfg,
    dreamwaq_cfg,
)
from dwqpp.modules.fusion import HeightDecoder, HeightEncoder, MultiModalMixer, concat_latents
from dwqpp.modules.memory_variants import ImplicitMemoryEncoder, newest_scan, split_scans
from dwqpp.modules.mixer import Mixer, MixerBlock
from dwqpp.modules.mlp import MLP
from dwqpp.modules.point_encoder import PointEncoder, confidence_filter, masked_max_pool, masked_mean_std
from dwqpp.modules.policy import (
    BlindPolicyOutput,
    DeployedPolicy,
    PolicyModule,
    PolicyOutput,
    bootstrap_velocity,
)
from dwqpp.modules.proprio_encoder import ProprioEncoder, ProprioOutput
from dwqpp.modules.reparam import GaussianHead, constrained_reparameterize, sample_eps

__all__ = [
    "MLP", "VARIANTS", "Actor", "ActorCriticCfg", "BlindPolicyOutput", "ContextCfg",
    "ContextOutput", "Critic", "DeployedPolicy", "DreamWaQEncoder", "DreamWaQppEncoder",
    "GaussianHead", "HeightDecoder", "HeightEncoder", "ImplicitMemoryEncoder", "Mixer", "MixerBlock",
    "MultiModalMixer", "PointEncoder", "PolicyModule", "PolicyOutput", "ProprioEncoder", "ProprioOutput",
    "bootstrap_velocity", "concat_latents", "confidence_filter", "constrained_reparameterize", "cpu_context_cfg",
    "dreamwaq_cfg", "masked_max_pool", "masked_mean_std", "newest_scan", "sample_eps", "split_scans",
]  # fmt: skip

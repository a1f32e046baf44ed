"""The ablation variants of the paper's table (DreamWaQ++ Sec. Ablation Study) and the blind DreamWaQ baseline."""

from __future__ import annotations

import dataclasses

from dwqpp.training.config import TrainCfg, blind

ABLATIONS = ("none", "blind", "no_memory", "implicit_memory", "no_fusion", "no_contrastive", "no_versatility")


def apply_ablation(cfg: TrainCfg, ablation: str) -> TrainCfg:
    """A config for one row of the ablation table; ``"none"`` is DreamWaQ++ itself, ``"blind"`` is DreamWaQ."""
    if ablation not in ABLATIONS:
        raise ValueError(f"ablation must be one of {ABLATIONS}, got {ablation!r}")
    if ablation == "none":
        return cfg
    if ablation == "blind":
        return blind(cfg)
    if ablation in ("no_memory", "implicit_memory"):
        return dataclasses.replace(cfg, context=dataclasses.replace(cfg.context, variant=ablation))
    if ablation == "no_fusion":
        ctx = dataclasses.replace(cfg.context, variant="no_fusion", z_pe=cfg.context.z_p + cfg.context.z_e)
        return dataclasses.replace(cfg, context=ctx)
    term = {"no_contrastive": "contrastive", "no_versatility": "versatility"}[ablation]
    return dataclasses.replace(cfg, loss=dataclasses.replace(cfg.loss, **{term: None}))

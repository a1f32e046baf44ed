"""The latent analysis as a report section: embeddings, cross-modal correlation and latent modulation plots."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import matplotlib

from dwqpp import keys

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import torch

from dwqpp.evaluation import scenarios as S
from dwqpp.evaluation.latent import (
    alive_samples,
    cross_correlation,
    embed_pacmap,
    gait_statistics,
    modulation_dims,
    scaled_latents,
)
from dwqpp.evaluation.runner import checkpoint_policy, run_scenario
from dwqpp.training.config import TrainCfg

SCALES = (0.1, 1.0, 3.0)


def latent_scenarios(seconds: float = 5.0) -> list[S.Scenario]:
    def short(sc: S.Scenario, name: str) -> S.Scenario:
        return dataclasses.replace(sc, name=name, seconds=seconds, vx_max=None, vx=0.6)

    return [short(S.flat(), "flat"), short(S.stairs_easy(), "stairs_10cm"), short(S.stairs_hard(), "stairs_20cm"),
            short(S.discrete(), "discrete")]


def analyze_latents(cfg: TrainCfg, model_state: dict, *, robots: int, seed: int, out_dir: Path,
                    physics: str = "randomized", starts: dict[str, float] | None = None) -> dict:
    """Run the latent scenarios under ``physics`` from ``starts`` (:func:`~dwqpp.evaluation.runner.run_scenario`),
    write latent_pacmap.png, latent_correlation.png, latent_modulation.png."""
    if cfg.blind:
        return {"skipped": "blind policy: no exteroceptive latent"}
    policy = checkpoint_policy(cfg, model_state)
    encoder = policy.agent.encoder                                                  # type: ignore[attr-defined]
    lat: dict[str, dict[str, np.ndarray]] = {keys.Z_P: {}, keys.Z_E: {}, keys.Z_PE: {}}
    corr: dict[str, float] = {}
    heat: dict[str, np.ndarray] = {}
    for sc in latent_scenarios():
        rec = run_scenario(cfg, policy, sc, num_robots=robots, seed=seed, keep_records=True, physics=physics,
                           starts=starts)["records"]
        for k in lat:
            lat[k][sc.name] = alive_samples(rec[k], rec["term"]).numpy()
        c = cross_correlation(torch.as_tensor(lat[keys.Z_P][sc.name]), torch.as_tensor(lat[keys.Z_E][sc.name]))
        corr[sc.name] = float(c.abs().mean())
        heat[sc.name] = c.numpy()
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for ax, key in zip(axes, lat, strict=True):
        for name, y in embed_pacmap(lat[key], seed=seed).items():
            ax.scatter(y[:, 0], y[:, 1], s=3, label=name)
        ax.set_title(f"PaCMAP of {key}")
    axes[0].legend(markerscale=4, fontsize=7)
    fig.tight_layout()
    fig.savefig(out_dir / "latent_pacmap.png", dpi=110)
    plt.close(fig)
    fig, axes = plt.subplots(1, len(heat), figsize=(4 * len(heat), 3.6))
    im = None
    for ax, (name, h) in zip(axes, heat.items(), strict=True):
        im = ax.imshow(h, vmin=-1, vmax=1, cmap="coolwarm")
        ax.set_title(f"{name}: mean |corr| {corr[name]:.2f}", fontsize=9)
        ax.set_xlabel("z_e dim")
        ax.set_ylabel("z_p dim")
    if im is not None:
        fig.colorbar(im, ax=axes, shrink=0.8)
    fig.savefig(out_dir / "latent_correlation.png", dpi=110)
    plt.close(fig)
    stairs = latent_scenarios()[1]
    dims = modulation_dims(torch.as_tensor(lat[keys.Z_PE][stairs.name]), offset=cfg.context.z_p)
    mod = {}
    for s in SCALES:
        with scaled_latents(encoder, dims, s):
            rec = run_scenario(cfg, policy, stairs, num_robots=robots, seed=seed, keep_records=True,
                               physics=physics, starts=starts)["records"]
        mod[str(s)] = gait_statistics(rec["foot_h"], rec["foot_contact"], rec["term"], cfg.env.physics.control_dt)
    fig, axes = plt.subplots(1, 2, figsize=(8, 3.2))
    for ax, key in zip(axes, ("swing_height_m", "gait_frequency_hz"), strict=True):
        ax.bar([str(s) for s in SCALES], [mod[str(s)][key] for s in SCALES])
        ax.set_xlabel(f"scale of z_pe dims {dims}")
        ax.set_ylabel(key)
    fig.tight_layout()
    fig.savefig(out_dir / "latent_modulation.png", dpi=110)
    plt.close(fig)
    return {"cross_modal_mean_abs_corr": corr, "modulation_dims": dims, "modulation": mod}

"""Latent analysis beyond the paper's figures: PaCMAP embeddings per terrain, cross-modal correlation, modulation.

(DreamWaQ++ Sec. Embedding Analysis, Cross-Modal Feature Correlation, Latent Modulation for Gait Control.)
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import torch
from torch import Tensor, nn


def cross_correlation(a: Tensor, b: Tensor, eps: float = 1e-8) -> Tensor:
    """Pearson correlation between every feature of a [M, Za] and of b [M, Zb]. Returns [Za, Zb] in [-1, 1]."""
    a = (a - a.mean(0)) / (a.std(0, unbiased=False) + eps)
    b = (b - b.mean(0)) / (b.std(0, unbiased=False) + eps)
    return (a.T @ b / a.shape[0]).clamp(-1.0, 1.0)


def alive_samples(x: Tensor, terminated: Tensor) -> Tensor:
    """Rows of x [T, N, Z] while the robot was alive, flattened to [M, Z]."""
    t_fall = torch.where(terminated.any(0), terminated.float().argmax(0), torch.full((x.shape[1],), x.shape[0]))
    alive = torch.arange(x.shape[0])[:, None] < t_fall[None]
    return x[alive]


def embed_pacmap(groups: dict[str, np.ndarray], *, seed: int = 0, max_per_group: int = 600) -> dict[str, np.ndarray]:
    """One 2-D PaCMAP embedding (Wang et al. 2021) of all groups together, split back per group."""
    import pacmap

    rng = np.random.default_rng(seed)
    parts, names = [], []
    for name, x in groups.items():
        keep = rng.permutation(len(x))[:max_per_group]
        parts.append(x[keep])
        names += [name] * len(keep)
    data = np.concatenate(parts).astype(np.float32)
    y = pacmap.PaCMAP(n_components=2, n_neighbors=10, random_state=seed).fit_transform(data, init="pca")
    assert y is not None                                         # fit_transform returns the embedding [M, 2]
    names_arr = np.array(names)
    return {n: y[names_arr == n] for n in groups}


@contextmanager
def scaled_latents(encoder: nn.Module, dims: list[int], scale: float) -> Iterator[None]:
    """Within the block the encoder's z^pe dims are multiplied by ``scale`` before the actor reads them (latent
    modulation figure: the paper scales 4 exteroceptive dims by 0.1 / 1 / 3)."""

    def hook(module: nn.Module, args: tuple, out):
        z = out.z_pe.clone()
        z[..., dims] = z[..., dims] * scale
        return out._replace(z_pe=z)

    handle = encoder.register_forward_hook(hook)
    try:
        yield
    finally:
        handle.remove()


def gait_statistics(foot_h: Tensor, contact: Tensor, terminated: Tensor, dt: float) -> dict[str, float]:
    """Foot clearance (mean over swings of the highest foot height above the terrain) [m] and gait frequency
    (touchdowns per foot per second) [Hz] of robots while alive. foot_h, contact [T, N, 4]."""
    T = foot_h.shape[0]
    t_fall = torch.where(terminated.any(0), terminated.float().argmax(0), torch.full((foot_h.shape[1],), T))
    alive = (torch.arange(T)[:, None] < t_fall[None])[..., None].expand_as(contact)
    touchdown = contact[1:] & ~contact[:-1] & alive[1:]
    seconds = alive[..., 0].float().sum() * dt
    freq = float(touchdown.float().sum() / (4 * seconds.clamp(min=dt)))
    swing = ~contact & alive
    clearance = float(foot_h[swing].mean()) if swing.any() else 0.0
    return {"gait_frequency_hz": freq, "swing_height_m": clearance}


def modulation_dims(z_pe: Tensor, k: int = 4, offset: int = 32) -> list[int]:
    """The k exteroceptive dims (index >= offset, the z^e half of z^pe) with the largest spread, as the paper picks."""
    spread = z_pe[:, offset:].std(0)
    return (torch.topk(spread, k).indices + offset).tolist()


"""Exteroceptive encoder: PointNet + confidence filter + masked max-pool (DreamWaQ++ Eq. 4, Sec. Exteroceptive Encoder).

o^{e,K}_t [N, M, 3] (M = K*P re-projected memory points, validity mask [N, M]) -> pooled features [N, C]:

    psi_i   = psi^e(o_i)                            shared per-point MLP (PointNet backbone), >= 0
    sigma_i = sigma(o)_i                            per-point, per-feature "standard deviation" score, >= 0
    C_i     = psi_i * (1 - tanh(sigma_i))           confidence filter (Eq. 4)
    out     = max_{i valid} C_i                     masked max-pool (0 where a row has no valid point)

Choices (the paper is ambiguous; it calls sigma "a standard deviation operator that statistically assesses the
diversity of the input point cloud" and also a "shared confidence mask layer" fed with each point feature):
- sigma reads each point's feature *and* how far it lies from the cloud, in cloud standard deviations:
  d_i = |psi_i - mean_valid(psi)| / std_valid(psi) (per feature). ``confidence="diag"`` (default) learns a
  per-feature affine map sigma = softplus(a * d + b * psi + c) (3C parameters, O(C) per point);
  ``"linear"`` a shared Linear over [psi, d] (2C^2 per point, about the cost of the backbone again);
  ``"none"`` is plain PointNet max-pooling (ablation / test baseline). The statistics are masked and symmetric, so
  the output stays invariant to point order and to padding. ``c`` starts at -3 (mask ~0.95): the layer starts close
  to plain max-pooling. The outlier-cluster measurement in ``tests/modules/test_point_encoder.py`` compares them.
- psi^e ends with a ReLU, so features are >= 0 and multiplying by a mask in (0, 1] can only lower a point's vote in
  the max (with signed features a mask near 0 would *raise* negative ones).
- Invalid points are replaced by 0 before the MLP (garbage, inf or NaN never reach a gradient) and excluded from the
  statistics and from the max (``where`` with the dtype's lowest value, no boolean indexing: ONNX-exportable).
- Optional per-point age (control steps since the scan, times ``age_scale``) as a 4th input feature; off by default
  (Eq. 2 is a plain union of xyz points; see the README for the reasoning).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from dwqpp.modules.mlp import MLP

CONFIDENCE_KINDS = ("none", "diag", "linear")


def masked_max_pool(x: Tensor, mask: Tensor) -> Tensor:
    """out_c = max_{i: mask_i} x_ic, 0 for rows with no valid point. x: [N, M, C], mask: [N, M] bool -> [N, C]."""
    low = torch.finfo(x.dtype).min
    pooled = torch.where(mask[..., None], x, low).amax(dim=1)  # [N, C]
    any_valid = mask.to(x.dtype).amax(dim=1, keepdim=True) > 0  # [N, 1]
    return torch.where(any_valid, pooled, 0.0)


def masked_mean_std(x: Tensor, mask: Tensor, eps: float = 1e-6) -> tuple[Tensor, Tensor]:
    """Mean and std of the valid points. x: [N, M, C], mask: [N, M] bool -> ([N, 1, C], [N, 1, C])."""
    w = mask[..., None].to(x.dtype)  # [N, M, 1]
    count = w.sum(dim=1, keepdim=True).clamp(min=1.0)  # [N, 1, 1]
    mean = (x * w).sum(dim=1, keepdim=True) / count  # [N, 1, C]
    var = ((x - mean).pow(2) * w).sum(dim=1, keepdim=True) / count  # [N, 1, C]
    return mean, (var + eps).sqrt()


def confidence_filter(psi: Tensor, sigma: Tensor) -> Tensor:
    """C(o) = psi^e(o) * (1 - tanh(sigma(o))) (DreamWaQ++ Eq. 4). psi, sigma: [N, M, C] -> [N, M, C]."""
    return psi * (1.0 - torch.tanh(sigma))


class ConfidenceSigma(nn.Module):
    """sigma(o) >= 0 of Eq. 4 from each point feature and its deviation from the cloud (see module docstring).

    Args:
        channels: C, width of psi^e.
        kind: ``"diag"`` (per-feature affine) or ``"linear"`` (shared Linear over [psi, d]).
    """

    def __init__(self, channels: int, kind: str = "diag") -> None:
        super().__init__()
        self.kind = kind
        if kind == "diag":
            self.a = nn.Parameter(torch.zeros(channels))
            self.b = nn.Parameter(torch.zeros(channels))
            self.c = nn.Parameter(torch.full((channels,), -3.0))
        elif kind == "linear":
            self.linear = nn.Linear(2 * channels, channels)
            nn.init.zeros_(self.linear.weight)
            nn.init.constant_(self.linear.bias, -3.0)
        else:
            raise ValueError(f"kind must be 'diag' or 'linear', got {kind!r}")

    def forward(self, psi: Tensor, mask: Tensor) -> Tensor:
        """psi: [N, M, C] >= 0, mask: [N, M] bool -> sigma [N, M, C] >= 0."""
        mean, std = masked_mean_std(psi, mask)  # [N, 1, C] x 2
        d = (psi - mean).abs() / std  # [N, M, C], deviation in cloud stds
        if self.kind == "diag":
            return F.softplus(self.a * d + self.b * psi + self.c)
        return F.softplus(self.linear(torch.cat([psi, d], dim=-1)))


class PointEncoder(nn.Module):
    """PointNet psi^e + confidence filter (Eq. 4) + masked max-pool: [N, M, 3] -> [N, C] (DreamWaQ++ Eq. 4).

    Args:
        widths: per-point MLP widths, e.g. ``(64, 128)`` = 3-64-128; the last one is C.
        confidence: ``"diag"``, ``"linear"`` or ``"none"``.
        use_age: append the per-point age as a 4th input feature.
        age_scale: multiplier of the age (e.g. 1/25 makes 25 control steps = 0.5 s read 1).
    """

    def __init__(
        self,
        widths: tuple[int, ...] = (64, 128),
        confidence: str = "diag",
        use_age: bool = False,
        age_scale: float = 0.04,
    ) -> None:
        super().__init__()
        if len(widths) < 1:
            raise ValueError("widths must name at least one layer")
        if confidence not in CONFIDENCE_KINDS:
            raise ValueError(f"confidence must be one of {CONFIDENCE_KINDS}, got {confidence!r}")
        self.use_age, self.age_scale = use_age, age_scale
        in_dim = 4 if use_age else 3
        self.psi = MLP(in_dim, widths[:-1], widths[-1], out_act=nn.ReLU())
        self.sigma = ConfidenceSigma(widths[-1], confidence) if confidence != "none" else None
        self.out_dim = widths[-1]

    def point_features(self, points: Tensor, mask: Tensor, age: Tensor | None = None) -> Tensor:
        """Confidence-filtered per-point features C(o) [N, M, C] (before pooling); invalid points give psi(0)."""
        x = torch.where(mask[..., None], points, 0.0)  # [N, M, 3], garbage of invalid points removed
        if self.use_age:
            if age is None:
                raise ValueError("this PointEncoder was built with use_age=True: pass the per-point age [N, M]")
            a = torch.where(mask, age.to(points.dtype) * self.age_scale, 0.0)  # [N, M]
            x = torch.cat([x, a[..., None]], dim=-1)  # [N, M, 4]
        psi = self.psi(x)  # [N, M, C], >= 0
        if self.sigma is None:
            return psi
        return confidence_filter(psi, self.sigma(psi, mask))

    def forward(self, points: Tensor, mask: Tensor, age: Tensor | None = None) -> Tensor:
        """Encode a point cloud.

        Args:
            points: [N, M, 3] xyz in the current body frame [m]; invalid entries may hold anything.
            mask: [N, M] bool, True for valid points.
            age: [N, M] per-point age (control steps), only read when ``use_age``.

        Returns:
            Pooled features [N, C]; 0 for a row with no valid point.
        """
        return masked_max_pool(self.point_features(points, mask, age), mask)

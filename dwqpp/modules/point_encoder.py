"""Exteroceptive encoder: PointNet + confidence filter + masked max-pool (DreamWaQ++ Eq. 4, Sec. Exteroceptive Encoder).

o^{e,K}_t [N, M, 3] (M = K*P re-projected memory points, validity mask [N, M]) -> pooled features [N, C]:

    psi_i   = psi^e(o_i)                            shared per-point MLP (PointNet backbone), >= 0
    sigma_i = sigma(o)_i >= 0                       confidence score from the point and the cloud's statistics
    C_i     = psi_i * (1 - tanh(sigma_i))           confidence filter (Eq. 4)
    out     = max_{i valid} C_i                     masked max-pool (0 where a row has no valid point)

Choices (the paper calls sigma "a standard deviation operator that statistically assesses the diversity of the
input point cloud", fed with each point feature, giving "confidence masks based on the statistics of the raw
points"; it does not say whether the mask is per point or per feature):
- ``confidence="point"`` (default): one score per point from its feature and from how far the raw point lies
  from the cloud, in cloud standard deviations: d_i = |o_i - mean_valid(o)| / std_valid(o) (per axis, 3 numbers);
  sigma_i = softplus(u . psi_i + v . d_i + c), the mask broadcast over the features. Cheap: one dot product per
  point (the PointNet itself dominates the cost, see ``benchmarks/inference.py``). A per-feature variant
  (sigma_ij from the feature-space deviation |psi_ij - mean_j| / std_j, per-feature affine) was measured on the
  outlier task of the tests and did no better than plain max-pooling (RMSE 1.95 vs 1.66 cm, "point" 0.54 cm;
  1000 steps, seed 0) at about twice the training cost, so it was dropped.
- ``"none"``: plain PointNet max-pooling (ablation / test baseline).
  The statistics are masked and symmetric: the output stays invariant to point order and to masked padding.
  The score starts at softplus(-3) (mask ~0.95): the layer starts close to plain max-pooling.
- psi^e has ELU hidden layers and a ReLU output, so features are >= 0 and a mask in (0, 1] can only lower a
  point's vote in the max (with signed features a mask near 0 would *raise* negative ones). The validity (0 for
  invalid points) is folded into the mask, so the plain max over points is the masked max-pool (exact for features
  >= 0; no boolean indexing: ONNX-exportable; all-invalid rows give 0). ELU rather than ReLU hidden layers is
  measured: on the outlier task (300 steps, seeds 0-2) ELU gives 0.8-1.0 cm with the filter against 3.5-4.2 cm
  without; with ReLU hidden layers 1.3-2.0 against 1.7-2.3 cm.
- Invalid points are replaced by 0 before the MLP (garbage, inf or NaN never reach a value or a gradient) and are
  excluded from the statistics.
- Optional per-point age (control steps since the scan, times ``age_scale``) as a 4th input feature, off by default:
  Eq. 2 is a plain union of xyz points; the re-projection drift over the 0.5 s memory (~0.05 m/s velocity error x
  0.5 s ~ 2-3 cm) is small next to the injected sensor noise (0-30 cm), so the age adds little that the geometry
  does not carry; the deployed policy keeps the four inputs of the contract. ``use_age=True`` costs ~nothing.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from dwqpp.modules.mlp import MLP

CONFIDENCE_KINDS = ("point", "none")


def masked_max_pool(x: Tensor, mask: Tensor, nonnegative: bool = False) -> Tensor:
    """out_c = max_{i: mask_i} x_ic, 0 for rows with no valid point. x: [N, M, C], mask: [N, M] bool -> [N, C].

    ``nonnegative=True`` (x >= 0 guaranteed) uses max(x * mask), one pass and the same result.
    """
    if nonnegative:
        return (x * mask[..., None].to(x.dtype)).max(dim=1).values  # [N, C]; max (not amax): cheaper backward
    pooled = torch.where(mask[..., None], x, torch.finfo(x.dtype).min).amax(dim=1)  # [N, C]
    any_valid = mask.to(x.dtype).amax(dim=1, keepdim=True) > 0  # [N, 1]
    return torch.where(any_valid, pooled, 0.0)


def masked_mean_std(x: Tensor, mask: Tensor, eps: float = 1e-6) -> tuple[Tensor, Tensor]:
    """Mean and std of the valid points. x: [N, M, C], mask: [N, M] bool -> ([N, 1, C], [N, 1, C])."""
    w = mask[..., None].to(x.dtype)  # [N, M, 1]
    count = w.sum(dim=1, keepdim=True).clamp(min=1.0)  # [N, 1, 1]
    mean = (x * w).sum(dim=1, keepdim=True) / count  # [N, 1, C]
    var = ((x - mean).pow(2) * w).sum(dim=1, keepdim=True) / count  # [N, 1, C]
    return mean, (var + eps).sqrt()


def confidence_filter(psi: Tensor, sigma: Tensor, valid: Tensor | None = None) -> Tensor:
    """C(o) = psi^e(o) * (1 - tanh(sigma(o))) (DreamWaQ++ Eq. 4), optionally times a validity factor.

    Args:
        psi: point features [N, M, C].
        sigma: confidence scores [N, M, 1] (one per point) or [N, M, C].
        valid: optional [N, M, 1] factor (1 valid, 0 invalid), folded into the narrow weight before the one
            C-wide multiply (the broadcast multiplies dominate the PointNet's training cost).

    Returns:
        [N, M, C].
    """
    weight = 1.0 - torch.tanh(sigma)  # [N, M, 1 or C]
    if valid is not None:
        weight = weight * valid
    return psi * weight


class ConfidenceSigma(nn.Module):
    """sigma(o)_i = softplus(u . psi_i + v . |o_i - mean(o)| / std(o) + c) >= 0, one per point (DreamWaQ++ Eq. 4).

    Args:
        channels: C, width of psi^e.
        in_dim: raw point features (3, or 4 with the age).
    """

    def __init__(self, channels: int, in_dim: int = 3) -> None:
        super().__init__()
        self.u = nn.Linear(channels, 1)
        self.v = nn.Linear(in_dim, 1, bias=False)
        nn.init.zeros_(self.u.weight)
        nn.init.constant_(self.u.bias, -3.0)  # mask 1 - tanh(softplus(-3)) ~ 0.95 at start
        nn.init.zeros_(self.v.weight)

    def forward(self, x: Tensor, psi: Tensor, mask: Tensor) -> Tensor:
        """x: raw points [N, M, in_dim], psi: [N, M, C], mask: [N, M] bool -> sigma [N, M, 1] >= 0."""
        mean, std = masked_mean_std(x, mask)  # [N, 1, in_dim] x 2
        d = (x - mean).abs() / std  # [N, M, in_dim], deviation in cloud stds
        return F.softplus(self.u(psi) + self.v(d))  # [N, M, 1]


class PointEncoder(nn.Module):
    """PointNet psi^e + confidence filter (Eq. 4) + masked max-pool: [N, M, 3] -> [N, C] (DreamWaQ++ Eq. 4).

    Args:
        widths: per-point MLP widths, e.g. ``(64, 128)`` = 3-64-128; the last one is C.
        confidence: ``"point"`` (Eq. 4) or ``"none"`` (plain max-pool).
        use_age: append the per-point age as a 4th input feature.
        age_scale: multiplier of the age (e.g. 1/25 makes 25 control steps = 0.5 s read 1).
    """

    def __init__(
        self,
        widths: tuple[int, ...] = (64, 128),
        confidence: str = "point",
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
        self.sigma = ConfidenceSigma(widths[-1], in_dim) if confidence == "point" else None
        self.out_dim = widths[-1]

    def inputs(self, points: Tensor, mask: Tensor, age: Tensor | None = None) -> Tensor:
        """Sanitised per-point input [N, M, 3 or 4]: invalid points are 0, the age is appended when used."""
        x = torch.where(mask[..., None], points, 0.0)  # [N, M, 3], garbage of invalid points removed
        if not self.use_age:
            return x
        if age is None:
            raise ValueError("this PointEncoder was built with use_age=True: pass the per-point age [N, M]")
        a = torch.where(mask, age.to(points.dtype) * self.age_scale, 0.0)  # [N, M]
        return torch.cat([x, a[..., None]], dim=-1)  # [N, M, 4]

    def point_features(self, points: Tensor, mask: Tensor, age: Tensor | None = None) -> Tensor:
        """Confidence-filtered per-point features C(o) [N, M, C] >= 0 (Eq. 4), 0 for invalid points."""
        x = self.inputs(points, mask, age)  # [N, M, 3 or 4]
        psi = self.psi(x)  # [N, M, C], >= 0
        valid = mask[..., None].to(psi.dtype)  # [N, M, 1]
        if self.sigma is None:
            return psi * valid
        return confidence_filter(psi, self.sigma(x, psi, mask), valid)  # [N, M, C]

    def forward(self, points: Tensor, mask: Tensor, age: Tensor | None = None) -> Tensor:
        """Encode a point cloud.

        Args:
            points: [N, M, 3] xyz in the current body frame [m]; invalid entries may hold anything (inf, NaN).
            mask: [N, M] bool, True for valid points.
            age: [N, M] per-point age (control steps), only read when ``use_age``.

        Returns:
            Pooled features [N, C]; 0 for a row with no valid point.
        """
        # C(o) >= 0 and 0 at invalid points, so the plain max is the masked max-pool (masked_max_pool, nonnegative)
        return self.point_features(points, mask, age).max(dim=1).values  # [N, C]

"""Ray casting against a 2.5D terrain height function, vectorised over robots and rays.

MuJoCo's per-simulation ``Batch.ray`` tests every terrain geom for every ray (O(rays x geoms): about 1,600 box
geoms on the training grid), which made a 10 Hz depth scan cost more than the physics. The training terrain is a
height function z = h(x, y) with no overhangs (heightfield + boxes extruded from it, ``terrain.height_at``
reproduces MuJoCo's surface exactly), so a ray's first hit is where z_ray(t) first drops below h(x(t), y(t)):
march at ``step`` then bisect. ``tests/envs/test_raycast.py`` checks it against MuJoCo's own ray casts.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from torch import Tensor


def raycast_height_function(
    origins: Tensor,
    dirs: Tensor,
    height_fn: Callable[[Tensor], Tensor],
    max_range: float,
    step: float = 0.05,
    refine: int = 8,
) -> Tensor:
    """First hit distance of rays with the surface z = h(x, y), -1 for a miss within ``max_range``.

    Args:
        origins: [n, 3] one origin per robot (a camera), or [n, R, 3].
        dirs: [n, R, 3] unit directions (world frame).
        height_fn: xy [..., 2] -> z [...], the exact terrain height.
        max_range: [m].
        step: marching step [m]; features thinner than this along a ray can be skipped.
        refine: bisection iterations on the bracketing interval (error <= step / 2**refine).

    Returns:
        [n, R] distances [m].
    """
    o = origins if origins.dim() == 3 else origins[:, None].expand_as(dirs)            # [n, R, 3]
    M = max(1, int(max_range / step + 0.5))
    t = torch.arange(1, M + 1, dtype=dirs.dtype) * (max_range / M)                     # [M]
    p = o[..., None, :] + t[:, None] * dirs[..., None, :]                               # [n, R, M, 3]
    below = p[..., 2] <= height_fn(p[..., :2])                                          # [n, R, M]
    hit = below.any(-1)                                                                 # [n, R]
    k = below.to(torch.int8).argmax(-1)                                                 # first sample below
    hi = t[k]                                                                            # [n, R]
    lo = torch.where(k > 0, t[(k - 1).clamp(min=0)], torch.zeros_like(hi))
    for _ in range(refine):
        mid = 0.5 * (lo + hi)
        q = o + mid[..., None] * dirs                                                    # [n, R, 3]
        inside = q[..., 2] <= height_fn(q[..., :2])
        hi = torch.where(inside, mid, hi)
        lo = torch.where(inside, lo, mid)
    return torch.where(hit, hi, torch.full_like(hi, -1.0))

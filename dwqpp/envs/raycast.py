"""Ray casting against a 2.5D terrain height function, vectorised over robots and rays.

MuJoCo's per-simulation ``Batch.ray`` tests every terrain geom for every ray (O(rays x geoms): about 1,600 box
geoms on the training grid), which made a 10 Hz depth scan cost more than the physics. The training terrain is a
height function z = h(x, y) with no overhangs (heightfield + boxes extruded from it, ``terrain.height_at``
reproduces MuJoCo's surface exactly), so a ray's first hit is where z_ray(t) first drops below h(x(t), y(t)):
march at ``step`` (a chunk of samples at a time, only over the rays that have not hit yet) then bisect.
``tests/envs/test_raycast.py`` checks it against MuJoCo's own ray casts.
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
    chunk: int = 16,
) -> Tensor:
    """First hit distance of rays with the surface z = h(x, y), -1 for a miss within ``max_range``.

    Args:
        origins: [n, 3] one origin per robot (a camera), or [n, R, 3].
        dirs: [n, R, 3] unit directions (world frame).
        height_fn: xy [..., 2] -> z [...], the exact terrain height.
        max_range: [m].
        step: marching step [m]; features thinner than this along a ray can be skipped.
        refine: bisection iterations on the bracketing interval (error <= step / 2**refine).
        chunk: samples marched at a time; a ray stops marching after the chunk of its first hit (the result does not
            depend on it: most rays of a down-tilted camera hit within the first 1 m, so this saves most samples).

    Returns:
        [n, R] distances [m].
    """
    o = origins if origins.dim() == 3 else origins[:, None].expand_as(dirs)            # [n, R, 3]
    M = max(1, int(max_range / step + 0.5))
    dev = dirs.device
    t = torch.arange(1, M + 1, dtype=dirs.dtype, device=dev) * (max_range / M)         # [M]
    o_r, d_r = o.reshape(-1, 3), dirs.reshape(-1, 3)                                    # [n*R, 3]
    k = torch.zeros(o_r.shape[0], dtype=torch.long, device=dev)                        # first sample below
    hit = torch.zeros(o_r.shape[0], dtype=torch.bool, device=dev)
    todo = torch.arange(o_r.shape[0], device=dev)                                       # rays not below yet
    for m0 in range(0, M, chunk):
        p = o_r[todo, None] + t[m0 : m0 + chunk, None] * d_r[todo, None]              # [A, C, 3]
        below = p[..., 2] <= height_fn(p[..., :2])                                      # [A, C]
        now = below.any(-1)                                                             # [A]
        k[todo[now]] = m0 + below[now].to(torch.int8).argmax(-1)                        # first True of the chunk
        hit[todo[now]] = True
        todo = todo[~now]
        if todo.numel() == 0:
            break
    k, hit = k.reshape(dirs.shape[:-1]), hit.reshape(dirs.shape[:-1])                   # [n, R]
    hi = t[k]                                                                            # [n, R]
    lo = torch.where(k > 0, t[(k - 1).clamp(min=0)], torch.zeros_like(hi))
    for _ in range(refine):
        mid = 0.5 * (lo + hi)
        q = o + mid[..., None] * dirs                                                    # [n, R, 3]
        inside = q[..., 2] <= height_fn(q[..., :2])
        hi = torch.where(inside, mid, hi)
        lo = torch.where(inside, lo, mid)
    return torch.where(hit, hi, torch.full_like(hi, -1.0))

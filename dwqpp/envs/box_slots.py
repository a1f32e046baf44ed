"""Per-robot terrain box slots: each simulation carries only the terrain boxes near its robot.

MuJoCo's broadphase sweeps every world geom for every robot and substep; with the ~1,900 stair and obstacle boxes of
the training grid that alone doubled the physics cost. Each of the N simulations instead owns ``K`` (32) box geoms whose
per-simulation ``geom_pos`` / ``geom_size`` (``Batch.expand``) the env rewrites with the K boxes nearest its robot
whenever the robot has moved more than ``refresh`` from the centre of its last selection. Boxes within
``window - refresh`` of the robot are therefore always present (asserted in ``tests/envs/test_box_slots.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

PARK_DEPTH = -100.0  # z of an unused slot [m]: far below any terrain


@dataclass(frozen=True, kw_only=True)
class BoxSlotCfg:
    """K slots per robot, filled from a square window around it."""

    slots: int = 32                    # K box geoms per simulation (benchmarks/sim_throughput.py)
    window: float = 1.5                # half-size of the selection square [m]
    refresh: float = 0.75              # reselect after the robot moved this far [m]

    def __post_init__(self) -> None:
        if not (1 <= self.slots <= 1024):
            raise ValueError(f"slots must be in [1, 1024], got {self.slots}")
        if not (0.5 <= self.window <= 50.0):
            raise ValueError(f"window must be in [0.5, 50] m, got {self.window}")
        if not (0.0 < self.refresh < self.window):
            raise ValueError(f"refresh must be in (0, window={self.window}) m, got {self.refresh}")


def select_boxes(boxes: Tensor, xy: Tensor, window: float, slots: int) -> tuple[Tensor, Tensor, Tensor]:
    """The ``slots`` boxes nearest to each point, among those overlapping the square window around it.

    Args:
        boxes: [M, 6] centre xyz + half sizes (axis-aligned).
        xy: [n, 2] robot positions.
        window: half-size of the square [m].
        slots: K.

    Returns:
        centres [n, K, 3], half sizes [n, K, 3] (unused slots parked at ``PARK_DEPTH``, 1 cm cubes), and the number
        of boxes in each window [n] (more than K means the farthest ones were dropped).
    """
    n = xy.shape[0]
    if boxes.shape[0] == 0:
        park = torch.zeros(n, slots, 3)
        park[..., :2] = xy[:, None]
        park[..., 2] = PARK_DEPTH
        return park, torch.full((n, slots, 3), 0.01), torch.zeros(n, dtype=torch.long)
    gap = ((xy[:, None] - boxes[None, :, :2]).abs() - boxes[None, :, 3:5]).clamp(min=0)   # [n, M, 2] to the rect
    dist = gap.amax(-1)                                                                     # Chebyshev [n, M]
    inside = dist <= window
    key = torch.where(inside, dist, torch.full_like(dist, float("inf")))
    k = min(slots, boxes.shape[0])
    d, idx = torch.topk(key, k, dim=-1, largest=False)                                     # [n, k]
    used = torch.isfinite(d)
    sel = boxes[idx]                                                                        # [n, k, 6]
    centres = torch.zeros(n, slots, 3)
    halfs = torch.full((n, slots, 3), 0.01)
    centres[..., :2] = xy[:, None]
    centres[..., 2] = PARK_DEPTH
    centres[:, :k] = torch.where(used[..., None], sel[..., :3], centres[:, :k])
    halfs[:, :k] = torch.where(used[..., None], sel[..., 3:], halfs[:, :k])
    return centres, halfs, inside.sum(-1)

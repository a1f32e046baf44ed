"""Per-robot terrain box slots: each simulation carries only the terrain boxes near its robot.

MuJoCo's broadphase sweeps every world geom for every robot and substep; with the ~1,900 stair and obstacle boxes of
the training grid that alone doubled the physics cost. Each of the N simulations instead owns ``K`` (32) box geoms whose
per-simulation ``geom_pos`` / ``geom_size`` (``Batch.expand``) the env rewrites with the K boxes nearest its robot
whenever the robot has moved more than ``refresh`` from the centre of its last selection. Boxes within
``window - refresh`` of the robot are therefore always present (asserted in ``tests/envs/test_box_slots.py``).

:func:`build_box_grid` buckets the boxes once so that a selection reads only the few dozen boxes that can reach the
window instead of all of them (7,360 on the training grid); the result is the same set.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor

PARK_DEPTH = -100.0  # z of an unused slot [m]: far below any terrain


@dataclass(frozen=True, kw_only=True)
class BoxSlotCfg:
    """K slots per robot, filled from a square window around it."""

    slots: int = 32                    # K box geoms per simulation (benchmarks/sim_throughput.py)
    # half-size of the selection square [m]: at most 26 boxes of the training grid (20 of the evaluation tiles) in one
    # window, so none is dropped; 1.5 m held up to 41 on the stair tiles and dropped boxes in the robot's path
    window: float = 1.0
    # reselect after the robot moved this far [m]: the boxes within 0.6 m of it (a Go1's reach) are always there
    refresh: float = 0.4

    def __post_init__(self) -> None:
        if not (1 <= self.slots <= 1024):
            raise ValueError(f"slots must be in [1, 1024], got {self.slots}")
        if not (0.5 <= self.window <= 50.0):
            raise ValueError(f"window must be in [0.5, 50] m, got {self.window}")
        if not (0.0 < self.refresh < self.window):
            raise ValueError(f"refresh must be in (0, window={self.window}) m, got {self.refresh}")


@dataclass(frozen=True, eq=False)
class BoxGrid:
    """Boxes bucketed on a square lattice of ``pitch``: cell (a, b) lists every box that overlaps the window of
    some point in the cell, so a point's window is covered by its cell's list alone (no duplicates to merge)."""

    boxes: Tensor                      # [M + 1, 6] the boxes and a sentinel row (index M) far from everything
    ids: Tensor                        # [Gx, Gy, L] int32 box ids per cell, padded with M
    origin: tuple[float, float]        # world xy of the corner of cell (0, 0) [m]
    pitch: float                       # cell side [m]
    window: float                      # the window half-size the lists were built for [m]


def build_box_grid(boxes: Tensor, window: float, pitch: float = 1.0) -> BoxGrid:
    """Bucket boxes [M, 6] for :func:`select_boxes` with windows of half-size ``window`` (numpy, once per terrain).

    Box j belongs to every cell that meets its rectangle grown by ``window`` (Chebyshev), one cell of margin on each
    side. A point outside the lattice takes the nearest cell, whose list holds every box its window can reach.
    """
    if window <= 0.0 or pitch <= 0.0:
        raise ValueError(f"window and pitch must be > 0 m, got {window}, {pitch}")
    b = boxes.detach().cpu().double().numpy()                                   # [M, 6]
    m = b.shape[0]
    sentinel = torch.tensor([[1e9, 1e9, PARK_DEPTH, 0.0, 0.0, 0.0]], dtype=boxes.dtype, device=boxes.device)
    all_boxes = torch.cat((boxes.detach(), sentinel))                           # [M + 1, 6], on boxes' device
    if m == 0:
        return BoxGrid(all_boxes, torch.zeros(1, 1, 1, dtype=torch.int32, device=boxes.device), (0.0, 0.0), pitch,
                       window)
    lo = b[:, :2] - b[:, 3:5] - window                                          # [M, 2] grown rectangles
    hi = b[:, :2] + b[:, 3:5] + window
    origin = lo.min(0) - pitch                                                  # one cell of margin
    shape = np.floor((hi.max(0) - origin) / pitch).astype(np.int64) + 2         # [2] cells per axis
    a0 = np.maximum(np.floor((lo - origin) / pitch).astype(np.int64) - 1, 0)    # [M, 2] first / last cell met
    a1 = np.minimum(np.floor((hi - origin) / pitch).astype(np.int64) + 1, shape - 1)
    nx, ny = a1[:, 0] - a0[:, 0] + 1, a1[:, 1] - a0[:, 1] + 1                   # [M]
    per = nx * ny
    box = np.repeat(np.arange(m), per)                                          # [pairs]
    k = np.arange(per.sum()) - np.repeat(np.cumsum(per) - per, per)             # rank within the box's cells
    cell = (a0[box, 0] + k // ny[box]) * shape[1] + a0[box, 1] + k % ny[box]    # [pairs] flat cell index
    order = np.lexsort((box, cell))                                             # by cell, then box id
    cell, box = cell[order], box[order]
    counts = np.bincount(cell, minlength=int(shape.prod()))                     # [Gx * Gy]
    rank = np.arange(cell.size) - np.repeat(np.cumsum(counts) - counts, counts)
    ids = np.full((int(shape.prod()), max(int(counts.max()), 1)), m, dtype=np.int32)   # 3 MB on the training grid
    ids[cell, rank] = box
    return BoxGrid(all_boxes, torch.from_numpy(ids.reshape(int(shape[0]), int(shape[1]), -1)).to(boxes.device),
                   (float(origin[0]), float(origin[1])), pitch, window)


def select_boxes(boxes: Tensor, xy: Tensor, window: float, slots: int, grid: BoxGrid | None = None
                 ) -> tuple[Tensor, Tensor, Tensor]:
    """The ``slots`` boxes nearest to each point, among those overlapping the square window around it.

    Args:
        boxes: [M, 6] centre xyz + half sizes (axis-aligned).
        xy: [n, 2] robot positions.
        window: half-size of the square [m].
        slots: K.
        grid: :func:`build_box_grid` of ``boxes`` for this ``window``: reads each point's cell list [n, L] instead of
            all M boxes. Same boxes chosen (slots holding equally distant boxes may come in another order).

    Returns:
        centres [n, K, 3], half sizes [n, K, 3] (unused slots parked at ``PARK_DEPTH``, 1 cm cubes), and the number
        of boxes in each window [n] (more than K means the farthest ones were dropped).
    """
    n = xy.shape[0]
    if boxes.shape[0] == 0:
        park = torch.zeros(n, slots, 3, device=xy.device)
        park[..., :2] = xy[:, None]
        park[..., 2] = PARK_DEPTH
        return park, torch.full((n, slots, 3), 0.01, device=xy.device), torch.zeros(n, dtype=torch.long,
                                                                                      device=xy.device)
    if grid is not None:
        if grid.window < window:
            raise ValueError(f"grid was built for window {grid.window} m, smaller than window {window} m")
        gx, gy = grid.ids.shape[:2]
        a = ((xy[:, 0] - grid.origin[0]) / grid.pitch).floor().long().clamp_(0, gx - 1)   # [n]
        b = ((xy[:, 1] - grid.origin[1]) / grid.pitch).floor().long().clamp_(0, gy - 1)
        cb = grid.boxes[grid.ids[a, b]]                                                     # [n, L, 6]
    else:
        cb = boxes[None].expand(n, -1, -1)                                                 # [n, M, 6]
    gap = ((xy[:, None] - cb[..., :2]).abs() - cb[..., 3:5]).clamp(min=0)                 # [n, L, 2] to the rect
    dist = gap.amax(-1)                                                                     # Chebyshev [n, L]
    inside = dist <= window
    key = torch.where(inside, dist, torch.full_like(dist, float("inf")))
    k = min(slots, cb.shape[1])
    d, idx = torch.topk(key, k, dim=-1, largest=False)                                     # [n, k]
    used = torch.isfinite(d)
    sel = cb.gather(1, idx[..., None].expand(-1, -1, 6))                                   # [n, k, 6]
    centres = torch.zeros(n, slots, 3, device=xy.device)
    halfs = torch.full((n, slots, 3), 0.01, device=xy.device)
    centres[..., :2] = xy[:, None]
    centres[..., 2] = PARK_DEPTH
    centres[:, :k] = torch.where(used[..., None], sel[..., :3], centres[:, :k])
    halfs[:, :k] = torch.where(used[..., None], sel[..., 3:], halfs[:, :k])
    return centres, halfs, inside.sum(-1)

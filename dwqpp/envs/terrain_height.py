"""The exact surface height of a :class:`~dwqpp.envs.terrain.TerrainData`: z = max(heightfield on MuJoCo's
triangulation, box raster), in numpy (``height_at``) and batched torch (``height_at_torch``, ``height_at_packed``).
The layout and the surface definition: terrain.py's module docstring."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import torch
from torch import Tensor

if TYPE_CHECKING:   # terrain.py imports height_at from here
    from dwqpp.envs.terrain import TerrainData


def height_at(data: TerrainData, xy: np.ndarray) -> np.ndarray:
    """z(x, y) = max(heightfield on MuJoCo's triangulation, box raster cell); xy [..., 2] -> [...], float64.

    Queries outside the grid are clamped to its edge.
    """
    hf, rows, cols = data.hfield.astype(np.float64), data.hfield.shape[0], data.hfield.shape[1]
    fx = np.clip((xy[..., 0] - data.origin[0]) / data.resolution, 0.0, rows - 1)  # [...] lattice coordinates
    fy = np.clip((xy[..., 1] - data.origin[1]) / data.resolution, 0.0, cols - 1)
    i = np.minimum(np.floor(fx).astype(np.int64), rows - 2)
    j = np.minimum(np.floor(fy).astype(np.int64), cols - 2)
    u, v = fx - i, fy - j  # [...] in [0, 1]
    h00, h10, h01, h11 = hf[i, j], hf[i + 1, j], hf[i, j + 1], hf[i + 1, j + 1]
    z = np.where(u >= v, h00 + u * (h10 - h00) + v * (h11 - h10), h00 + v * (h01 - h00) + u * (h11 - h01))
    return np.maximum(z, data.box_raster[i, j])


def terrain_tensors(data: TerrainData, device: torch.device | str = "cpu") -> tuple[Tensor, Tensor]:
    """(hfield [R, C], box_raster [R-1, C-1]) as float32 tensors for :func:`height_at_torch`."""
    return (torch.tensor(data.hfield, dtype=torch.float32, device=device),
            torch.tensor(data.box_raster, dtype=torch.float32, device=device))  # fmt: skip


def _lattice(xy: Tensor, origin: tuple[float, float], res: float, rows: int, cols: int
             ) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    """Cell (i, j) as floats and in-cell coordinates (u, v) in [0, 1] of xy [..., 2] on a [rows, cols] vertex
    lattice, clamped to its edge. Returns four [P] tensors (P = xy.numel() / 2)."""
    fx = ((xy[..., 0] - origin[0]) / res).clamp_(0.0, rows - 1).reshape(-1)  # [P] lattice coordinates
    fy = ((xy[..., 1] - origin[1]) / res).clamp_(0.0, cols - 1).reshape(-1)
    i = fx.floor().clamp_(max=rows - 2)
    j = fy.floor().clamp_(max=cols - 2)
    return i, j, fx.sub_(i), fy.sub_(j)


def _triangle(h00: Tensor, h10: Tensor, h01: Tensor, h11: Tensor, u: Tensor, v: Tensor) -> Tensor:
    """MuJoCo's triangulation of a cell: z = h00 + a*(h_mid - h00) + b*(h11 - h_mid), a = max(u, v),
    b = min(u, v), h_mid = h10 if u >= v (triangle (i,j)-(i+1,j)-(i+1,j+1)) else h01. All [P]."""
    h_mid = torch.where(u >= v, h10, h01)
    return torch.addcmul(h00, torch.maximum(u, v), h_mid - h00).addcmul_(torch.minimum(u, v), h11 - h_mid)


def height_at_torch(hfield: Tensor, box: Tensor, origin: tuple[float, float], res: float, xy: Tensor) -> Tensor:
    """Torch twin of :func:`height_at`: hfield [R, C], box [R-1, C-1], xy [..., 2] -> [...] (no loops).

    Neighbour vertices are gathered through shifted views of the flat heightfield, so one int32 index serves all
    four; float32 index arithmetic is exact below 2^24 vertices (the default grid has 4.6M).
    """
    rows, cols = hfield.shape
    i, j, u, v = _lattice(xy, origin, res, rows, cols)
    kf = i * cols + j  # [P] flat index of vertex (i, j), as float
    k = kf.int()
    k_box = kf.sub_(i).int()  # cell (i, j) of the [R-1, C-1] raster: i*(C-1) + j
    flat = hfield.reshape(-1)
    z = _triangle(flat.index_select(0, k), flat[cols:].index_select(0, k), flat[1:].index_select(0, k),
                  flat[cols + 1 :].index_select(0, k), u, v)  # [P]
    return torch.maximum(z, box.reshape(-1).index_select(0, k_box)).reshape(xy.shape[:-1])


def pack_cells(hfield: Tensor, box: Tensor) -> Tensor:
    """Per raster cell (i, j) the row (h00, h10, h01, h11, box top): [R-1, C-1, 5], for :func:`height_at_packed`."""
    return torch.stack((hfield[:-1, :-1], hfield[1:, :-1], hfield[:-1, 1:], hfield[1:, 1:], box), -1).contiguous()


def height_at_packed(cells: Tensor, origin: tuple[float, float], res: float, xy: Tensor) -> Tensor:
    """:func:`height_at_torch` from :func:`pack_cells` rows: ONE gather of 5 contiguous floats per point instead of
    five scattered ones (the 191k-point height scan misses the cache on every gather). Bit-identical results.

    cells [R-1, C-1, 5], xy [..., 2] -> [...].
    """
    i, j, u, v = _lattice(xy, origin, res, cells.shape[0] + 1, cells.shape[1] + 1)
    k = (i * cells.shape[1] + j).int()  # [P] cell index (float arithmetic exact below 2^24 cells)
    h00, h10, h01, h11, top = cells.reshape(-1, 5).index_select(0, k).unbind(-1)  # [P] each
    return torch.maximum(_triangle(h00, h10, h01, h11, u, v), top).reshape(xy.shape[:-1])

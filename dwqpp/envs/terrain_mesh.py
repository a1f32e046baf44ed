"""A :class:`~dwqpp.envs.terrain.TerrainData` as MuJoCo's heightfield (``mujoco_hfield``, for the scene builder) and
as triangle meshes (``terrain_mesh``, ``tile_mesh``, for rerun and trimesh); conventions in terrain.py's docstring."""

from __future__ import annotations

import numpy as np
import trimesh

from dwqpp.envs.terrain import TerrainData


def mujoco_hfield(
    data: TerrainData, base_depth: float = 1.0
) -> tuple[np.ndarray, tuple[float, float, float, float], tuple[float, float, float]]:
    """(elevation [C, R] in [0, 1] TRANSPOSED to MuJoCo rows = y, size (rx, ry, range, base), geom pos (x, y, z_min)).

    MuJoCo's surface z = pos_z + elevation[r, c] * range then reproduces ``data.hfield[c, r]``. A flat terrain gets
    range 1 mm (MuJoCo needs a positive size) and all-zero elevation.
    """
    if base_depth <= 0.0:
        raise ValueError(f"base_depth must be > 0 m, got {base_depth}")
    hf = data.hfield.astype(np.float64)
    z_min, z_max = float(hf.min()), float(hf.max())
    span = z_max - z_min if z_max - z_min > 1e-6 else 1e-3
    elev = np.ascontiguousarray(((hf - z_min) / span).T, dtype=np.float32)  # [C, R] = [nrow (y), ncol (x)]
    rx, ry = (hf.shape[0] - 1) * data.resolution / 2, (hf.shape[1] - 1) * data.resolution / 2
    return elev, (rx, ry, span, base_depth), (data.origin[0] + rx, data.origin[1] + ry, z_min)


def _mesh(hf: np.ndarray, x0: float, y0: float, res: float, boxes: np.ndarray) -> trimesh.Trimesh:
    rows, cols = hf.shape
    gi, gj = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    verts = [np.stack([x0 + gi * res, y0 + gj * res, hf], -1).reshape(-1, 3)]  # [R*C, 3]
    k = (gi[:-1, :-1] * cols + gj[:-1, :-1]).reshape(-1)  # [cells] vertex (i, j)
    faces = [np.concatenate([np.stack([k, k + cols, k + cols + 1], -1),  # MuJoCo's diagonal, normals up
                             np.stack([k, k + cols + 1, k + 1], -1)])]  # fmt: skip
    if len(boxes):
        unit = trimesh.creation.box(extents=(2.0, 2.0, 2.0))
        corner = boxes[:, None, :3] + boxes[:, None, 3:] * unit.vertices[None]  # [M, 8, 3]
        verts.append(corner.reshape(-1, 3))
        faces.append((unit.faces[None] + rows * cols + 8 * np.arange(len(boxes))[:, None, None]).reshape(-1, 3))
    return trimesh.Trimesh(np.concatenate(verts), np.concatenate(faces), process=False)


def terrain_mesh(data: TerrainData) -> trimesh.Trimesh:
    """Whole terrain as one triangle mesh (heightfield on MuJoCo's triangulation + box geoms; not watertight)."""
    return _mesh(data.hfield.astype(np.float64), *data.origin, data.resolution, data.boxes.astype(np.float64))


def tile_mesh(data: TerrainData, level: int, col: int) -> trimesh.Trimesh:
    """Mesh of tile (level, col): its heightfield vertices and the boxes whose centre lies in it."""
    x_lo, x_hi, y_lo, y_hi = data.tile_bounds(level, col)
    n, res = round(data.tile_size / data.resolution), data.resolution
    i0, j0 = round((x_lo - data.origin[0]) / res), round((y_lo - data.origin[1]) / res)
    b = data.boxes.astype(np.float64)
    inside = (b[:, 0] >= x_lo) & (b[:, 0] < x_hi) & (b[:, 1] >= y_lo) & (b[:, 1] < y_hi)
    hf = data.hfield[i0 : i0 + n + 1, j0 : j0 + n + 1].astype(np.float64)
    return _mesh(hf, x_lo, y_lo, res, b[inside])

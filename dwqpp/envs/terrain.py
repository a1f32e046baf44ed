"""Procedural training / evaluation terrain: one heightfield plus axis-aligned boxes (legged_gym layout).

Parameters: docs/reference.md, "Terrain".

Layout (world frame, z up). Vertex (i, j) of ``hfield`` [R, C] is at (x0 + i*res, y0 + j*res): axis 0 (i) runs
along +x, axis 1 (j) along +y. The tile grid is ``num_levels`` rows along x (difficulty d = level / (num_levels - 1),
d = 0 for a single level) by ``num_cols`` columns along y (tile kind by proportions), each ``tile_size`` square,
inside a flat border of ``border_size``; (x0, y0) = (-border, -border), so tile (level, col) spans
x in [level*tile, (level+1)*tile), y in [col*tile, (col+1)*tile). Robots spawn at ``tile_origins[level, col]``:
the tile centre and the ground height there.

Surface (terrain_height.py). ``height_at`` = max(heightfield, box raster): the heightfield is interpolated on MuJoCo's
own triangulation (each cell split along its (i, j)-(i+1, j+1) diagonal; ``mj_rayHfield`` / ``mjc_ConvexHField``), so
it is exact, not bilinear; ``box_raster[i, j]`` is the top of the highest box over cell
[x0 + i*res, x0 + (i+1)*res) x [y0 + j*res, ...), or ``NO_BOX`` (-1000 m, finite) where there is none. Box edges lie
on the lattice, so the floor-cell lookup is exact. Each box's bottom is the lowest heightfield vertex under it.

MuJoCo (terrain_mesh.py, for the scene builder). ``mujoco_hfield(data)`` returns the elevation ALREADY TRANSPOSED to
MuJoCo's layout, shape [C, R] = [nrow, ncol]: MuJoCo rows run along y and columns along x, vertex (r, c) at local
(-rx + c*2rx/(ncol-1), -ry + r*2ry/(nrow-1)), height pos_z + data[r, c]*size[2]. Declare
``<hfield name=.. nrow=C ncol=R size="rx ry range base"/>`` WITHOUT ``elevation`` and, after compiling, write
``model.hfield_data[:] = data.ravel()``: the XML ``elevation`` attribute is re-normalised and its rows are flipped
(measured, mujoco 4.0.1). Place the geom at ``pos``; add each ``boxes`` row as a world box geom (centre, half sizes).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from dwqpp.envs.terrain_height import height_at
from dwqpp.envs.terrain_tiles import KINDS, TileGeom, TileParams, build_tile

NO_BOX = -1.0e3  # box_raster value where no box covers a cell [m]: finite, below any surface
GROUND_BOX_KINDS = ("flat", "discrete", "stairs_down", "linear_stairs")  # ground at z = 0 made of one box per tile
GROUND_DEPTH = -0.5  # heightfield under a ground box [m]

DEFAULT_TYPES = ("flat", "rough", "slope_up", "slope_down", "stairs_up", "stairs_down", "discrete", "gap")
DEFAULT_PROPORTIONS = (0.0625, 0.125, 0.125, 0.125, 0.1875, 0.1875, 0.125, 0.0625)  # 1,2,2,2,3,3,2,1 of 16 columns


@dataclass(frozen=True, kw_only=True)
class TerrainCfg:
    """Terrain grid (legged_gym curriculum terrain; step height scaled to 0.27 m for DreamWaQ++).

    Parameters: docs/reference.md, "Terrain".
    """

    tile_types: tuple[str, ...] = DEFAULT_TYPES  # kinds that proportions refer to
    proportions: tuple[float, ...] = DEFAULT_PROPORTIONS  # share of columns per kind (normalised)
    num_levels: int = 10  # rows along x; d = level / (num_levels - 1)
    num_cols: int = 16  # columns along y
    tile_size: float = 8.0  # [m]
    border_size: float = 3.0  # flat margin around the grid [m]
    resolution: float = 0.05  # heightfield lattice [m]
    platform_size: float = 3.0  # flat centre square [m]
    rough_height: tuple[float, float] = (0.02, 0.08)  # noise half-range a at d = 0 and d = 1 [m]
    rough_cell: float = 0.2  # noise lattice [m]
    max_slope: float = 0.4  # tan(slope) at d = 1 (~21.8 deg)
    slope_rough_height: float = 0.0  # noise half-range on slopes [m] (legged_gym "rough slope" uses 0.05)
    min_step_height: float = 0.05  # rise at d = 0 [m]
    max_step_height: float = 0.27  # rise at d = 1 [m]
    step_run: float = 0.3  # [m] (0.6 for the long-run variant)
    obstacle_height: tuple[float, float] = (0.05, 0.25)  # discrete tops ~ U(min, min + (max - min)*d) [m]
    obstacle_size: tuple[float, float] = (1.0, 2.0)  # side range [m]
    obstacle_count: int = 20
    max_gap_width: float = 1.0  # at d = 1 [m]
    gap_depth: float = 1.0  # [m]
    # terrain boxes are cut into pieces of at most this side [m]: MuJoCo tests every robot geom within a box's bounding
    # sphere, so an 8 m ground box costs narrow-phase tests against the whole robot (benchmarks/RESULTS.md); 0 keeps
    # them whole
    max_box_size: float = 2.0

    def __post_init__(self) -> None:
        def need(ok: bool, msg: str) -> None:
            if not ok:
                raise ValueError(msg)

        need(0.0 < self.resolution <= 0.1, f"resolution must be in (0, 0.1] m, got {self.resolution}")
        need(self.tile_size > 0.0, f"tile_size must be > 0 m, got {self.tile_size}")
        n = self.tile_size / self.resolution
        need(
            abs(n - round(n)) < 1e-6 and round(n) % 2 == 0 and n >= 2,
            f"tile_size ({self.tile_size}) must be an even multiple (>= 2) of resolution ({self.resolution})",
        )
        b = self.border_size / self.resolution
        need(
            self.border_size >= 0.0 and abs(b - round(b)) < 1e-6,
            f"border_size must be >= 0 and a multiple of resolution ({self.resolution}), got {self.border_size}",
        )
        need(self.num_levels >= 1, f"num_levels must be >= 1, got {self.num_levels}")
        need(self.num_cols >= 1, f"num_cols must be >= 1, got {self.num_cols}")
        need(len(self.tile_types) >= 1 and set(self.tile_types) <= set(KINDS),
             f"tile_types must be a non-empty subset of {KINDS}, got {self.tile_types}")  # fmt: skip
        need(
            len(self.proportions) == len(self.tile_types),
            f"proportions must have one entry per tile type ({len(self.tile_types)}), got {len(self.proportions)}",
        )
        need(all(p >= 0.0 for p in self.proportions) and sum(self.proportions) > 0.0,
             f"proportions must be >= 0 with a sum > 0, got {self.proportions}")  # fmt: skip
        need(0.0 <= self.platform_size < self.tile_size,
             f"platform_size must be in [0, tile_size={self.tile_size}) m, got {self.platform_size}")  # fmt: skip
        need(0.0 <= self.rough_height[0] <= self.rough_height[1] <= 0.5,
             f"rough_height must satisfy 0 <= lo <= hi <= 0.5 m, got {self.rough_height}")  # fmt: skip
        need(self.rough_cell >= self.resolution, f"rough_cell must be >= resolution, got {self.rough_cell}")
        need(0.0 <= self.max_slope <= 2.0, f"max_slope (tan) must be in [0, 2], got {self.max_slope}")
        need(self.slope_rough_height >= 0.0, f"slope_rough_height must be >= 0 m, got {self.slope_rough_height}")
        need(0.0 <= self.min_step_height <= self.max_step_height <= 0.3,
             f"step heights must satisfy 0 <= min_step_height <= max_step_height <= 0.3 m, "
             f"got {self.min_step_height}, {self.max_step_height}")  # fmt: skip
        need(0.0 < self.step_run <= 2.0, f"step_run must be in (0, 2] m, got {self.step_run}")
        need(0.0 <= self.obstacle_height[0] <= self.obstacle_height[1],
             f"obstacle_height must satisfy 0 <= min <= max, got {self.obstacle_height}")  # fmt: skip
        need(0.0 < self.obstacle_size[0] <= self.obstacle_size[1] <= self.tile_size,
             f"obstacle_size must satisfy 0 < min <= max <= tile_size, got {self.obstacle_size}")  # fmt: skip
        need(self.obstacle_count >= 0, f"obstacle_count must be >= 0, got {self.obstacle_count}")
        need(self.max_box_size == 0.0 or self.max_box_size >= self.resolution,
             f"max_box_size must be 0 (no cutting) or >= resolution ({self.resolution}) m, got {self.max_box_size}")
        need(0.0 <= self.max_gap_width < self.tile_size / 2,
             f"max_gap_width must be in [0, tile_size/2) m, got {self.max_gap_width}")  # fmt: skip
        need(self.gap_depth >= 0.0, f"gap_depth must be >= 0 m, got {self.gap_depth}")

    @property
    def tile_cells(self) -> int:
        """Lattice cells per tile side."""
        return round(self.tile_size / self.resolution)

    @property
    def max_box_cells(self) -> int:
        """Longest box side in lattice cells (0: boxes are not cut)."""
        return round(self.max_box_size / self.resolution)

    @property
    def border_cells(self) -> int:
        """Lattice cells in the border."""
        return round(self.border_size / self.resolution)

    @property
    def shape(self) -> tuple[int, int]:
        """(R, C) heightfield vertices."""
        return (self.num_levels * self.tile_cells + 2 * self.border_cells + 1,
                self.num_cols * self.tile_cells + 2 * self.border_cells + 1)  # fmt: skip

    @property
    def difficulties(self) -> tuple[float, ...]:
        """d per level: level / (num_levels - 1), 0 for a single level."""
        return tuple(lv / max(self.num_levels - 1, 1) for lv in range(self.num_levels))

    @property
    def columns(self) -> tuple[str, ...]:
        """Kind of each column: column c takes the kind whose cumulative-proportion bin holds (c + 0.5)/num_cols."""
        cum = np.cumsum(self.proportions) / sum(self.proportions)
        idx = np.searchsorted(cum, (np.arange(self.num_cols) + 0.5) / self.num_cols, side="right")
        return tuple(self.tile_types[min(int(k), len(self.tile_types) - 1)] for k in idx)


def tile_params(cfg: TerrainCfg, kind: str, difficulty: float) -> TileParams:
    """Resolve a tile's geometry at difficulty d in [0, 1] (legged_gym: slope 0.4d, rise 0.05+0.22d, gap 1.0d)."""
    if not 0.0 <= difficulty <= 1.0:
        raise ValueError(f"difficulty must be in [0, 1], got {difficulty}")
    d = difficulty
    rough = cfg.rough_height[0] + (cfg.rough_height[1] - cfg.rough_height[0]) * d
    return TileParams(
        kind=kind,
        rough_height=rough if kind == "rough" else cfg.slope_rough_height,
        rough_cell=cfg.rough_cell,
        slope=cfg.max_slope * d,
        step_rise=cfg.min_step_height + (cfg.max_step_height - cfg.min_step_height) * d,
        step_run=cfg.step_run,
        platform_size=cfg.platform_size,
        obstacle_height_min=cfg.obstacle_height[0],
        obstacle_height_max=cfg.obstacle_height[0] + (cfg.obstacle_height[1] - cfg.obstacle_height[0]) * d,
        obstacle_size_min=cfg.obstacle_size[0],
        obstacle_size_max=cfg.obstacle_size[1],
        obstacle_count=cfg.obstacle_count,
        gap_width=cfg.max_gap_width * d,
        gap_depth=cfg.gap_depth,
    )


@dataclass(frozen=True, kw_only=True, eq=False)
class TerrainData:
    """Generated terrain (arrays read-only). Conventions in the module docstring."""

    hfield: np.ndarray  # [R, C] float32 vertex heights [m], axis 0 along x
    box_raster: np.ndarray  # [R-1, C-1] float32 highest box top per cell, NO_BOX where none [m]
    boxes: np.ndarray  # [M, 6] float32 centre xyz + half sizes [m]
    origin: tuple[float, float]  # world (x0, y0) of vertex (0, 0) [m]
    resolution: float  # [m]
    tile_origins: np.ndarray  # [num_levels, num_cols, 3] float32 spawn points (tile centre, ground z) [m]
    tile_types: tuple[str, ...]  # kind per column
    tile_params: tuple[tuple[TileParams, ...], ...]  # [num_levels][num_cols] resolved geometry
    tile_size: float  # [m]
    border_size: float  # [m]
    num_levels: int

    @property
    def num_cols(self) -> int:
        """Tile columns (along y)."""
        return len(self.tile_types)

    def tile_bounds(self, level: int, col: int) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of tile (level, col) [m]."""
        xa, ya = self.origin[0] + self.border_size + level * self.tile_size, self.origin[1] + self.border_size
        return (xa, xa + self.tile_size, ya + col * self.tile_size, ya + (col + 1) * self.tile_size)


def _split_boxes(cell: np.ndarray, top: np.ndarray, max_cells: int) -> tuple[np.ndarray, np.ndarray]:
    """Cut half-open cell rectangles [M, 4] into pieces of at most ``max_cells`` per side (0: unchanged)."""
    if max_cells <= 0 or len(cell) == 0:
        return cell, top
    out_c, out_t = [], []
    for (a0, a1, b0, b1), t in zip(cell.tolist(), top.tolist(), strict=True):
        na, nb = -(-(a1 - a0) // max_cells), -(-(b1 - b0) // max_cells)   # pieces per axis, near-equal sizes
        ea = np.linspace(a0, a1, na + 1).round().astype(np.int64)
        eb = np.linspace(b0, b1, nb + 1).round().astype(np.int64)
        for i in range(na):
            for j in range(nb):
                out_c.append((ea[i], ea[i + 1], eb[j], eb[j + 1]))
                out_t.append(t)
    return np.array(out_c, dtype=np.int64).reshape(-1, 4), np.array(out_t, dtype=np.float64)


def _assemble(grid: list[list[TileParams]], n: int, border: int, res: float, rng: np.random.Generator,
              max_box_cells: int = 0) -> TerrainData:
    levels, cols = len(grid), len(grid[0])
    hf = np.zeros((levels * n + 2 * border + 1, cols * n + 2 * border + 1))  # [R, C]
    cells, tops = [], []
    for lv, row in enumerate(grid):
        for c, p in enumerate(row):
            g: TileGeom = build_tile(p, n, res, rng)
            oi, oj = border + lv * n, border + c * n
            hf[oi : oi + n + 1, oj : oj + n + 1] = g.heights  # shared edge vertices: the later tile wins
            cells.append(g.cells + np.array([oi, oi, oj, oj]))
            tops.append(g.tops)
            if p.kind in GROUND_BOX_KINDS and n > 2:
                # flat ground as one box (top z = 0) over a hidden heightfield: box-sphere contacts cost about half
                # of heightfield-sphere ones; the tile's edge vertices keep their height for the neighbours
                hf[oi + 1 : oi + n, oj + 1 : oj + n] = np.minimum(hf[oi + 1 : oi + n, oj + 1 : oj + n], GROUND_DEPTH)
                cells.append(np.array([[oi, oi + n, oj, oj + n]]))
                tops.append(np.array([0.0]))
    cell = np.concatenate(cells).reshape(-1, 4)  # [M, 4] global half-open cell ranges
    top = np.concatenate(tops)  # [M]
    cell, top = _split_boxes(cell, top, max_box_cells)
    bottom = np.array([hf[a0 : a1 + 1, b0 : b1 + 1].min() for a0, a1, b0, b1 in cell])  # [M] rests on the hfield
    keep = top > bottom  # a box buried under the heightfield changes nothing: drop it
    cell, top, bottom = cell[keep], top[keep], bottom[keep]
    raster = np.full((hf.shape[0] - 1, hf.shape[1] - 1), NO_BOX)  # [R-1, C-1]
    for (a0, a1, b0, b1), t in zip(cell, top, strict=True):
        raster[a0:a1, b0:b1] = np.maximum(raster[a0:a1, b0:b1], t)
    x0 = y0 = -border * res
    lo = np.stack([x0 + cell[:, 0] * res, y0 + cell[:, 2] * res, bottom], -1)  # [M, 3]
    hi = np.stack([x0 + cell[:, 1] * res, y0 + cell[:, 3] * res, top], -1)
    boxes = np.concatenate([(lo + hi) / 2, (hi - lo) / 2], -1)  # [M, 6]
    tile = n * res
    cx = x0 + (border + (np.arange(levels) + 0.5) * n) * res  # [L] tile centres [m]
    cy = y0 + (border + (np.arange(cols) + 0.5) * n) * res  # [C_tiles]
    xy = np.stack(np.meshgrid(cx, cy, indexing="ij"), -1)  # [L, C_tiles, 2]
    data = TerrainData(
        hfield=_frozen(hf), box_raster=_frozen(raster), boxes=_frozen(boxes), origin=(x0, y0), resolution=res,
        tile_origins=np.zeros((levels, cols, 3), np.float32), tile_types=tuple(p.kind for p in grid[0]),
        tile_params=tuple(tuple(r) for r in grid), tile_size=tile, border_size=border * res, num_levels=levels,
    )  # fmt: skip
    origins = np.concatenate([xy, height_at(data, xy)[..., None]], -1)  # [L, C_tiles, 3]
    return replace(data, tile_origins=_frozen(origins))


def _frozen(a: np.ndarray) -> np.ndarray:
    out = np.ascontiguousarray(a, dtype=np.float32)
    out.setflags(write=False)
    return out


def generate_terrain(cfg: TerrainCfg, *, rng: np.random.Generator) -> TerrainData:
    """Build the curriculum grid: rows = difficulty levels along x, columns = kinds along y (legged_gym layout)."""
    kinds = cfg.columns
    grid = [[tile_params(cfg, k, d) for k in kinds] for d in cfg.difficulties]
    return _assemble(grid, cfg.tile_cells, cfg.border_cells, cfg.resolution, rng, cfg.max_box_cells)


def single_tile_terrain(
    tile: str | TileParams,
    *,
    difficulty: float = 1.0,
    cfg: TerrainCfg | None = None,
    rng: np.random.Generator,
) -> TerrainData:
    """One tile (evaluation / tests). ``tile`` is a kind resolved at ``difficulty`` with ``cfg``, or explicit params.

    Example: a 35 deg ramp is ``TileParams(kind="ramp", ramp_angle_deg=35.0)``; a straight staircase up along +x is
    ``TileParams(kind="linear_stairs", step_rise=0.2, step_run=0.3, num_steps=8)`` (first edge at centre + 1 m).
    """
    cfg = TerrainCfg(num_levels=1, num_cols=1) if cfg is None else cfg
    params = tile_params(cfg, tile, difficulty) if isinstance(tile, str) else tile
    return _assemble([[params]], cfg.tile_cells, cfg.border_cells, cfg.resolution, rng, cfg.max_box_cells)

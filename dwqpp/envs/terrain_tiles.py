"""Per-type terrain tile builders on the height-map lattice (legged_gym terrain tiles; docs/reference.md, "Terrain").

A tile is ``n`` lattice cells on a side (``n + 1`` vertices), cell size ``res``. Its builder returns a
:class:`TileGeom`: vertex heights (the heightfield part) and axis-aligned boxes given as half-open *cell* index
ranges, so every box edge lies on the lattice by construction. Heights are relative to the tile edge, which is at
z = 0 for every kind except ``rough`` (noise) and ``ramp`` (its top landing runs to the far edge).

Naming follows what a robot spawned at the tile centre meets when it walks outward: ``stairs_up`` / ``slope_up``
put the centre platform LOW (a pit) so walking out climbs; ``stairs_down`` / ``slope_down`` put it HIGH.
Evaluation kinds ``linear_stairs`` and ``ramp`` rise along +x only, starting ``start_offset`` ahead of the centre.

Geometry rules (exact on the lattice; ``run``, sizes and offsets are rounded to whole cells):
    stairs (pyramid): the outer band of width ``run`` stays at 0, then square rings of width ``run``, the innermost
        square (>= ``platform_size``) is the centre platform. Down: a ring of 4 boxes per step (top k*rise) around
        the platform box (top S*rise).
        Up: the heightfield is a pit at -S*rise over the stair square, rings are 4 boxes each (top -k*rise), and a
        one-cell frame box (top 0) hides the one-cell heightfield wall at the pit rim; the centre platform (the pit
        floor) is a box too, over heightfield lowered by ``PIT_DEPTH`` (box contacts are cheaper).
    slope (pyramid frustum): h = ±slope * min(distance to the tile edge, (tile - platform)/2), each face planar.
    gap: a square moat of rim-to-rim width ``gap_width`` around the platform; its walls slope within one cell.
    discrete: ``obstacle_count`` boxes with sides U{size range} and tops U(h_min, h_max), clear of the platform.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

KINDS = (
    "flat", "rough", "slope_up", "slope_down", "stairs_up", "stairs_down", "discrete", "gap",
    "linear_stairs", "ramp",
)  # fmt: skip


@dataclass(frozen=True, kw_only=True)
class TileParams:
    """Geometry of one tile, already resolved from a difficulty (see ``terrain.tile_params``) or given explicitly."""

    kind: str
    rough_height: float = 0.0  # half-range of U(-a, a) vertex noise [m] (rough; added on slopes if > 0)
    rough_cell: float = 0.2  # noise lattice spacing, bilinearly upsampled [m]
    slope: float = 0.0  # tan of the slope angle (pyramid slopes)
    ramp_angle_deg: float = 35.0  # ramp inclination [deg]
    ramp_length: float = 2.0  # horizontal length of the ramp [m]
    step_rise: float = 0.0  # stair rise [m]
    step_run: float = 0.3  # stair run (tread depth) [m]
    num_steps: int = 8  # linear_stairs only; pyramid stairs fill the tile down to the platform
    platform_size: float = 3.0  # flat centre square of slope / stairs / gap / discrete tiles [m]
    start_offset: float = 1.0  # linear kinds: first edge at centre + start_offset along +x [m]
    obstacle_height_min: float = 0.05  # discrete: top height ~ U(min, max) [m]
    obstacle_height_max: float = 0.05
    obstacle_size_min: float = 1.0  # discrete: side lengths ~ U{min..max} on the lattice [m]
    obstacle_size_max: float = 2.0
    obstacle_count: int = 20
    gap_width: float = 0.0  # rim-to-rim moat width [m]
    gap_depth: float = 1.0  # moat depth [m]

    def measure(self) -> tuple[str, str, str] | None:
        """What the curriculum's levels change on this kind: (name, unit, value), e.g. ("rise", "cm", "11.4");
        None for the kinds whose levels change roughness or obstacle heights only (flat, rough, discrete, ramp)."""
        if "stairs" in self.kind:
            return "rise", "cm", f"{100 * self.step_rise:.1f}"
        if "slope" in self.kind:
            return "slope", "", f"{self.slope:.2f}"                            # tan of the angle
        return ("gap", "m", f"{self.gap_width:.2f}") if self.kind == "gap" else None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {self.kind!r}")
        for name in ("rough_height", "slope", "ramp_length", "step_rise", "platform_size", "start_offset",
                     "obstacle_height_min", "gap_width", "gap_depth"):  # fmt: skip
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if not self.rough_cell > 0.0:
            raise ValueError(f"rough_cell must be > 0, got {self.rough_cell}")
        if not 0.0 <= self.ramp_angle_deg < 90.0:
            raise ValueError(f"ramp_angle_deg must be in [0, 90), got {self.ramp_angle_deg}")
        if not 0.0 < self.step_run <= 2.0:
            raise ValueError(f"step_run must be in (0, 2] m, got {self.step_run}")
        if self.num_steps < 0 or self.obstacle_count < 0:
            raise ValueError(f"num_steps and obstacle_count must be >= 0, got {self.num_steps}, {self.obstacle_count}")
        if self.obstacle_height_max < self.obstacle_height_min:
            raise ValueError(
                f"obstacle_height_max must be >= obstacle_height_min ({self.obstacle_height_min}), "
                f"got {self.obstacle_height_max}"
            )
        if not 0.0 < self.obstacle_size_min <= self.obstacle_size_max:
            raise ValueError(
                f"obstacle sizes must satisfy 0 < obstacle_size_min <= obstacle_size_max, "
                f"got {self.obstacle_size_min}, {self.obstacle_size_max}"
            )


@dataclass(frozen=True, eq=False)
class TileGeom:
    """Builder output: vertex heights and boxes as half-open cell ranges (a along x, b along y).

    ``heights`` [n+1, n+1] [m]; ``cells`` [M, 4] int (a_lo, a_hi, b_lo, b_hi); ``tops`` [M] box top heights [m].
    """

    heights: np.ndarray
    cells: np.ndarray
    tops: np.ndarray


PIT_DEPTH = -0.5  # heightfield under the box floor of a stairs-up pit, below the floor [m]


def _cells(length: float, res: float) -> int:
    """Length [m] -> whole lattice cells (rounded)."""
    return round(length / res + 1e-9)


def _geom(heights: np.ndarray, boxes: list[tuple[int, int, int, int, float]]) -> TileGeom:
    cells = np.array([b[:4] for b in boxes], dtype=np.int64).reshape(-1, 4)  # [M, 4]
    tops = np.array([b[4] for b in boxes], dtype=np.float64)  # [M]
    keep = (cells[:, 1] > cells[:, 0]) & (cells[:, 3] > cells[:, 2])  # drop empty rectangles
    return TileGeom(heights, cells[keep], tops[keep])


def _inset(p: TileParams, n: int, res: float) -> int:
    """Cells from the tile edge to the centre platform, whose side n - 2*inset is >= 2 cells."""
    return max(0, min((n - _cells(p.platform_size, res)) // 2, n // 2 - 1))


def _ring(n: int, a: int, b: int, top: float) -> list[tuple[int, int, int, int, float]]:
    """Square annulus between insets a < b of the tile [0, n)^2 as 4 non-overlapping boxes."""
    return [
        (a, b, a, n - a, top),  # low-x strip
        (n - b, n - a, a, n - a, top),  # high-x strip
        (b, n - b, a, b, top),  # low-y strip
        (b, n - b, n - b, n - a, top),  # high-y strip
    ]


def rough_noise(n: int, res: float, amplitude: float, cell: float, rng: np.random.Generator) -> np.ndarray:
    """h ~ U(-a, a) on a coarse lattice of spacing ``cell``, bilinearly upsampled to [n+1, n+1] vertices."""
    k = max(1, _cells(cell, res))  # fine cells per coarse cell
    m = math.ceil(n / k)
    coarse = rng.uniform(-amplitude, amplitude, size=(m + 1, m + 1))  # [m+1, m+1]
    t = np.arange(n + 1) / k  # fine vertex -> coarse coordinate
    lo = np.minimum(np.floor(t).astype(np.int64), m - 1)
    w = t - lo
    interp = np.zeros((n + 1, m + 1))  # [n+1, m+1] linear interpolation matrix
    interp[np.arange(n + 1), lo] = 1.0 - w
    interp[np.arange(n + 1), lo + 1] += w
    return interp @ coarse @ interp.T  # [n+1, n+1]


def _stairs(p: TileParams, n: int, res: float, up: bool) -> TileGeom:
    r = max(1, _cells(p.step_run, res))
    steps = _inset(p, n, res) // r  # S: the centre square keeps >= platform_size
    h = np.zeros((n + 1, n + 1))
    if steps == 0:
        return _geom(h, [])
    if not up:  # centre high: a ring of 4 boxes per step and the platform box, none inside another (nested solid
        # boxes all pass the bounding-sphere test against every robot geom: 2.5x the narrow-phase cost of flat ground)
        boxes = [b for k in range(1, steps) for b in _ring(n, k * r, (k + 1) * r, k * p.step_rise)]
        a = steps * r
        return _geom(h, [*boxes, (a, n - a, a, n - a, steps * p.step_rise)])
    floor = -steps * p.step_rise
    h[r : n - r + 1, r : n - r + 1] = floor  # the pit, under the rings
    a = steps * r  # the centre platform [a, n - a)^2 is a box (box contacts cost less than heightfield ones) over a
    h[a + 1 : n - a, a + 1 : n - a] = floor + PIT_DEPTH  # hidden heightfield; its rim vertices keep the floor height
    boxes = _ring(n, r - 1, r, 0.0)  # frame hiding the heightfield rim wall
    for k in range(1, steps):
        boxes += _ring(n, k * r, (k + 1) * r, -k * p.step_rise)
    return _geom(h, [*boxes, (a, n - a, a, n - a, floor)])


def _slope(p: TileParams, n: int, res: float, up: bool, rng: np.random.Generator) -> TileGeom:
    a = np.arange(n + 1)
    to_edge = np.minimum(a, n - a)  # [n+1] cells to the nearest edge along one axis
    dist = np.minimum(to_edge[:, None], to_edge[None, :]) * res  # [n+1, n+1] Chebyshev distance to the edge [m]
    h = p.slope * np.minimum(dist, _inset(p, n, res) * res)  # flat platform beyond the inset
    h = -h if up else h
    if p.rough_height > 0.0:
        h = h + rough_noise(n, res, p.rough_height, p.rough_cell, rng)
    return _geom(h, [])


def _discrete(p: TileParams, n: int, res: float, rng: np.random.Generator) -> TileGeom:
    lo_c, hi_c = max(1, _cells(p.obstacle_size_min, res)), max(1, _cells(p.obstacle_size_max, res))
    hi_c = min(hi_c, n)
    lo_c = min(lo_c, hi_c)
    c0 = _inset(p, n, res)
    c1 = n - c0  # platform cells [c0, c1)^2 stay clear
    boxes: list[tuple[int, int, int, int, float]] = []
    for _ in range(50 * p.obstacle_count):  # rejection sampling, bounded; draws never depend on the heights
        if len(boxes) == p.obstacle_count:
            break
        wa, wb = rng.integers(lo_c, hi_c + 1, size=2)
        a0, b0 = rng.integers(0, n - wa + 1), rng.integers(0, n - wb + 1)
        u = rng.uniform()
        if a0 < c1 and a0 + wa > c0 and b0 < c1 and b0 + wb > c0:
            continue
        top = p.obstacle_height_min + (p.obstacle_height_max - p.obstacle_height_min) * u  # ~ U(h_min, h_max)
        boxes.append((int(a0), int(a0 + wa), int(b0), int(b0 + wb), top))
    return _geom(np.zeros((n + 1, n + 1)), boxes)


def _gap(p: TileParams, n: int, res: float) -> TileGeom:
    rim = n // 2 - _inset(p, n, res)  # platform rim, in cells from the centre
    w = min(_cells(p.gap_width, res), n // 2 - rim - 1)  # keep one ground cell at the tile edge
    a = np.abs(np.arange(n + 1) - n // 2)
    cheb = np.maximum(a[:, None], a[None, :])  # [n+1, n+1] Chebyshev distance from the centre [cells]
    h = np.where((cheb > rim) & (cheb < rim + w), -p.gap_depth, 0.0)  # vertices strictly between the two rims
    return _geom(h, [])


def _linear_stairs(p: TileParams, n: int, res: float) -> TileGeom:
    r, first = max(1, _cells(p.step_run, res)), n // 2 + _cells(p.start_offset, res)
    if first + p.num_steps * r > n:
        raise ValueError(
            f"num_steps ({p.num_steps}) x step_run ({p.step_run} m) must fit in the half tile after start_offset "
            f"({p.start_offset} m): at most {(n - first) // r} steps for a {n * res:g} m tile"
        )
    # one column per step reaching one cell under the next step (no crack between neighbours), the last to the tile
    # edge; nested boxes to the tile edge put dozens within a robot's reach and overflowed its box slots (box_slots.py)
    ends = [first + k * r + 1 for k in range(1, p.num_steps)] + [n]
    boxes = [(first + (k - 1) * r, ends[k - 1], 0, n, k * p.step_rise) for k in range(1, p.num_steps + 1)]
    return _geom(np.zeros((n + 1, n + 1)), boxes)


def _ramp(p: TileParams, n: int, res: float) -> TileGeom:
    first, length = n // 2 + _cells(p.start_offset, res), _cells(p.ramp_length, res)
    if first + length > n:
        raise ValueError(
            f"start_offset + ramp_length ({p.start_offset} + {p.ramp_length} m) must fit in the half tile "
            f"({n * res / 2:g} m)"
        )
    run = np.clip(np.arange(n + 1) - first, 0, length) * res  # [n+1] horizontal distance up the ramp [m]
    h = np.repeat((math.tan(math.radians(p.ramp_angle_deg)) * run)[:, None], n + 1, axis=1)  # rises along +x
    return _geom(h, [])


def build_tile(p: TileParams, n: int, res: float, rng: np.random.Generator) -> TileGeom:
    """Build one tile of ``n`` cells (``n`` even) of size ``res`` [m] from its parameters."""
    if n < 2 or n % 2:
        raise ValueError(f"tile cells n must be even and >= 2, got {n}")
    if p.kind == "flat":
        return _geom(np.zeros((n + 1, n + 1)), [])
    if p.kind == "rough":
        return _geom(rough_noise(n, res, p.rough_height, p.rough_cell, rng), [])
    if p.kind in ("slope_up", "slope_down"):
        return _slope(p, n, res, p.kind == "slope_up", rng)
    if p.kind in ("stairs_up", "stairs_down"):
        return _stairs(p, n, res, p.kind == "stairs_up")
    if p.kind == "discrete":
        return _discrete(p, n, res, rng)
    if p.kind == "gap":
        return _gap(p, n, res)
    if p.kind == "linear_stairs":
        return _linear_stairs(p, n, res)
    return _ramp(p, n, res)

"""Tests of the procedural terrain: geometry properties, MuJoCo agreement, torch twin, meshes, config errors."""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from dwqpp.envs.terrain import NO_BOX, TerrainCfg, TerrainData, generate_terrain, single_tile_terrain, tile_params
from dwqpp.envs.terrain_height import height_at, height_at_packed, height_at_torch, pack_cells, terrain_tensors
from dwqpp.envs.terrain_mesh import mujoco_hfield, terrain_mesh, tile_mesh
from dwqpp.envs.terrain_tiles import KINDS, TileParams

GRID_KINDS = ("flat", "rough", "slope_up", "slope_down", "stairs_up", "stairs_down", "discrete", "gap")
SMALL = TerrainCfg(num_levels=1, num_cols=1, tile_size=4.0, border_size=0.5, platform_size=1.0,
                   obstacle_count=6, obstacle_size=(0.3, 0.8))  # fmt: skip


def _mujoco_heights(data: TerrainData, xy: np.ndarray) -> np.ndarray:
    """Cast vertical rays in a MuJoCo model built from ``mujoco_hfield`` + box geoms; returns hit heights [P]."""
    elev, size, pos = mujoco_hfield(data)
    boxes = "".join(
        f"<geom type='box' pos='{b[0]} {b[1]} {b[2]}' size='{b[3]} {b[4]} {b[5]}'/>" for b in data.boxes.tolist()
    )
    xml = (
        f"<mujoco><asset><hfield name='t' nrow='{elev.shape[0]}' ncol='{elev.shape[1]}' "
        f"size='{size[0]} {size[1]} {size[2]} {size[3]}'/></asset><worldbody>"
        f"<geom type='hfield' hfield='t' pos='{pos[0]} {pos[1]} {pos[2]}'/>{boxes}</worldbody></mujoco>"
    )
    m = mujoco.MjModel.from_xml_string(xml)
    m.hfield_data[:] = elev.ravel()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    top, down, gid = 20.0, np.array([0.0, 0.0, -1.0]), np.zeros(1, np.int32)
    return np.array([top - mujoco.mj_ray(m, d, np.array([x, y, top]), down, None, 1, -1, gid) for x, y in xy])


def _mixed_grid() -> TerrainData:
    cfg = replace(SMALL, num_levels=2, num_cols=8, tile_types=GRID_KINDS, proportions=(1.0,) * 8,
                  slope_rough_height=0.03)  # fmt: skip
    return generate_terrain(cfg, rng=np.random.default_rng(3))


@pytest.mark.parametrize(
    ("field", "value"),
    [("tile_size", 0.0), ("tile_size", 1.03), ("num_levels", 0), ("resolution", 0.2), ("resolution", 0.0),
     ("max_step_height", 0.35), ("step_run", 0.0), ("step_run", 2.5), ("proportions", (1.0, -1.0)),
     ("proportions", (0.0, 0.0)), ("border_size", -1.0), ("platform_size", 9.0)],
)  # fmt: skip
def test_cfg_validation_names_the_field(field: str, value: object) -> None:
    kw: dict[str, object] = {field: value}
    if field == "proportions":
        kw["tile_types"] = ("flat", "rough")
    with pytest.raises(ValueError, match=field):
        TerrainCfg(**kw)  # type: ignore[arg-type]  # kw built per case


def test_tile_params_validation_names_the_field() -> None:
    with pytest.raises(ValueError, match="kind"):
        TileParams(kind="lava")
    with pytest.raises(ValueError, match="step_run"):
        TileParams(kind="stairs_up", step_run=3.0)
    with pytest.raises(ValueError, match="num_steps"):
        single_tile_terrain(TileParams(kind="linear_stairs", step_rise=0.1, num_steps=40), rng=np.random.default_rng())


def test_tile_measure_names_what_the_levels_change() -> None:
    cfg = TerrainCfg()
    assert tile_params(replace(cfg, min_step_height=0.07, max_step_height=0.27), "stairs_up", 0.5).measure() == (
        "rise", "cm", "17.0")
    assert TileParams(kind="slope_down", slope=0.25).measure() == ("slope", "", "0.25")
    assert TileParams(kind="gap", gap_width=0.3).measure() == ("gap", "m", "0.30")
    assert TileParams(kind="discrete").measure() is None and TileParams(kind="rough").measure() is None


def test_default_columns_follow_proportions() -> None:
    cols = TerrainCfg().columns
    assert [cols.count(k) for k in GRID_KINDS] == [1, 2, 2, 2, 3, 3, 2, 1]


def test_difficulty_schedule_matches_reference_at_both_ends() -> None:
    cfg = TerrainCfg()
    lo, hi = (tile_params(cfg, "stairs_up", d) for d in (0.0, 1.0))
    assert lo.step_rise == pytest.approx(0.05) and hi.step_rise == pytest.approx(0.27)
    assert hi.slope == pytest.approx(0.4) and math.degrees(math.atan(hi.slope)) == pytest.approx(21.8, abs=0.1)
    assert (hi.obstacle_height_min, hi.obstacle_height_max) == pytest.approx((0.05, 0.25))
    assert (lo.gap_width, hi.gap_width) == pytest.approx((0.0, 1.0))
    assert cfg.difficulties[0] == 0.0 and cfg.difficulties[-1] == 1.0


@settings(max_examples=15, deadline=None)
@given(
    tile=st.sampled_from([2.0, 3.0, 4.0]), levels=st.integers(1, 3), cols=st.integers(1, 4),
    weights=st.lists(st.floats(0.0, 1.0), min_size=8, max_size=8).filter(lambda w: sum(w) > 0.1),
    seed=st.integers(0, 2**16),
)  # fmt: skip
def test_grid_invariants(tile: float, levels: int, cols: int, weights: list[float], seed: int) -> None:
    cfg = TerrainCfg(num_levels=levels, num_cols=cols, tile_size=tile, border_size=0.5, platform_size=1.0,
                     tile_types=GRID_KINDS, proportions=tuple(weights), obstacle_size=(0.2, 0.6), obstacle_count=4,
                     max_gap_width=0.5, slope_rough_height=0.02)  # fmt: skip
    data = generate_terrain(cfg, rng=np.random.default_rng(seed))
    rows, ncols = cfg.shape
    assert data.hfield.shape == (rows, ncols) and data.box_raster.shape == (rows - 1, ncols - 1)
    assert data.tile_origins.shape == (levels, cols, 3) and data.tile_types == cfg.columns
    assert np.isfinite(data.hfield).all() and np.isfinite(data.box_raster).all()
    assert (data.hfield > NO_BOX).all() and (data.box_raster >= NO_BOX).all()
    b = data.boxes.astype(np.float64)
    assert (b[:, 3:] > 0).all()
    for lo in (b[:, :2] - b[:, 3:5], b[:, :2] + b[:, 3:5]):  # every box edge on the lattice
        k = (lo - np.array(data.origin)) / data.resolution
        np.testing.assert_allclose(k, np.round(k), atol=1e-3)
    # raster == naive max over the boxes covering the point (half-open footprints), at random points
    rng = np.random.default_rng(seed)
    xy = rng.uniform(data.origin, np.array(data.origin) + (np.array(data.hfield.shape) - 1) * data.resolution,
                     size=(300, 2))  # fmt: skip
    inside = (np.abs(xy[:, None, :] - b[None, :, :2]) < b[None, :, 3:5]).all(-1)  # [P, M]
    naive = np.where(inside, (b[:, 2] + b[:, 5])[None], NO_BOX).max(-1, initial=NO_BOX)  # [P]
    i, j = ((xy - np.array(data.origin)) // data.resolution).astype(int).T
    np.testing.assert_allclose(data.box_raster[i, j], naive, atol=1e-5)
    assert (height_at(data, xy) >= data.hfield.min() - 1e-6).all()
    # boxes rest on the heightfield: bottom <= every vertex under the footprint
    for row in b:
        lo = np.round((row[:2] - row[3:5] - np.array(data.origin)) / data.resolution).astype(int)
        hi = np.round((row[:2] + row[3:5] - np.array(data.origin)) / data.resolution).astype(int)
        assert row[2] - row[5] <= data.hfield[lo[0] : hi[0] + 1, lo[1] : hi[1] + 1].min() + 1e-5


@pytest.mark.parametrize("run", [0.3, 0.6])
@pytest.mark.parametrize("d", [0.0, 0.5, 1.0])
@pytest.mark.parametrize("kind", ["stairs_up", "stairs_down"])
def test_pyramid_stairs_rise_and_run(kind: str, d: float, run: float) -> None:
    cfg = TerrainCfg(num_levels=1, num_cols=1, step_run=run)
    data = single_tile_terrain(kind, difficulty=d, cfg=cfg, rng=np.random.default_rng(0))
    rise, sign = 0.05 + 0.22 * d, (-1.0 if kind == "stairs_up" else 1.0)
    steps = int((cfg.tile_size - cfg.platform_size) / 2 / run + 1e-9)
    x_lo, _, y_lo, _ = data.tile_bounds(0, 0)
    cy = y_lo + cfg.tile_size / 2
    for direction in (+1, -1):  # from the tile edge inward, both x directions: tread k is at k * rise
        edge = x_lo if direction > 0 else x_lo + cfg.tile_size
        xs = edge + direction * (np.arange(steps + 1) + 0.5) * run
        z = height_at(data, np.stack([xs, np.full_like(xs, cy)], -1))
        np.testing.assert_allclose(z, sign * rise * np.arange(steps + 1), atol=1e-5)
    assert data.tile_origins[0, 0, 2] == pytest.approx(sign * steps * rise, abs=1e-5)
    near_edge = edge + direction * np.array([0.01, run - 0.01])  # both ends of the outer tread: flat, no ramp
    z = height_at(data, np.stack([near_edge, np.full(2, cy)], -1))
    assert z[0] == pytest.approx(z[1], abs=1e-6)


def test_linear_stairs_and_ramp_rise_along_x() -> None:
    stairs = TileParams(kind="linear_stairs", step_rise=0.2, step_run=0.6, num_steps=4, start_offset=1.0)
    data = single_tile_terrain(stairs, rng=np.random.default_rng(0))
    cx, cy, cz = data.tile_origins[0, 0]
    xs = cx + 1.0 + (np.arange(4) + 0.5) * 0.6
    z = height_at(data, np.stack([xs, np.full(4, cy)], -1))
    np.testing.assert_allclose(z, 0.2 * np.arange(1, 5), atol=1e-5)
    assert cz == pytest.approx(0.0) and height_at(data, np.array([cx + 0.99, cy])) == pytest.approx(0.0)
    ramp_tile = TileParams(kind="ramp", ramp_angle_deg=35.0, ramp_length=2.0)
    ramp = single_tile_terrain(ramp_tile, rng=np.random.default_rng())
    xs = cx + 1.0 + np.array([0.3, 1.7])
    z = height_at(ramp, np.stack([xs, np.full(2, cy)], -1))
    assert (z[1] - z[0]) / 1.4 == pytest.approx(math.tan(math.radians(35.0)), rel=1e-5)


@pytest.mark.parametrize("d", [0.25, 1.0])
def test_slope_angle_and_gap_width(d: float) -> None:
    for kind, sign in (("slope_up", -1.0), ("slope_down", 1.0)):
        data = single_tile_terrain(kind, difficulty=d, rng=np.random.default_rng(0))
        n = data.hfield.shape[1] // 2  # centre row along x (single tile)
        i0 = round(data.border_size / data.resolution)
        grad = np.diff(data.hfield[i0 : i0 + 40, n].astype(np.float64)) / data.resolution  # first 2 m from the edge
        np.testing.assert_allclose(grad, sign * 0.4 * d, atol=1e-4)
    gap = single_tile_terrain("gap", difficulty=d, rng=np.random.default_rng(0))
    cx, cy, cz = gap.tile_origins[0, 0]
    xs = cx + 1.5 + np.linspace(0.051, d - 0.051, 5)  # strictly inside the moat (platform 3 m)
    assert cz == 0.0 and (height_at(gap, np.stack([xs, np.full(5, cy)], -1)) == -1.0).all()
    assert height_at(gap, np.array([[cx + 1.5 + d + 0.01, cy]]))[0] == 0.0


@pytest.mark.parametrize("kind", ["rough", "slope_down", "stairs_up", "stairs_down", "discrete", "gap"])
def test_difficulty_monotone(kind: str) -> None:
    def peak(d: float) -> float:  # same seed: same layout, heights scale with d
        data = single_tile_terrain(kind, difficulty=d, rng=np.random.default_rng(7))
        x0, y0 = data.origin
        n = data.hfield.shape
        gx, gy = np.meshgrid(x0 + (np.arange(n[0] - 1) + 0.5) * data.resolution,
                             y0 + (np.arange(n[1] - 1) + 0.5) * data.resolution, indexing="ij")
        return float(np.abs(height_at(data, np.stack([gx, gy], -1))).max())   # the surface, not hidden ground

    peaks = [peak(d) for d in np.linspace(0.0, 1.0, 5)]
    assert all(a <= b + 1e-6 for a, b in itertools.pairwise(peaks)) and peaks[-1] > peaks[0]


def test_discrete_obstacles_in_range_and_clear_of_platform() -> None:
    whole = TerrainCfg(num_levels=1, num_cols=1, max_box_size=0.0)                     # boxes not cut into pieces
    data = single_tile_terrain("discrete", difficulty=1.0, cfg=whole, rng=np.random.default_rng(1))
    obstacles = data.boxes[data.boxes[:, 3] < data.tile_size / 2 - 1e-6]           # minus the ground box
    tops = obstacles[:, 2] + obstacles[:, 5]
    assert len(tops) == 20 and (tops >= 0.05 - 1e-6).all() and (tops <= 0.25 + 1e-6).all()
    cx, cy, cz = data.tile_origins[0, 0]
    assert cz == 0.0 and height_at(data, np.array([[cx + 1.45, cy - 1.45], [cx, cy]])).max() == 0.0


def test_height_at_matches_mujoco_ray_casts() -> None:
    data = _mixed_grid()
    rng = np.random.default_rng(0)
    hi = np.array(data.origin) + (np.array(data.hfield.shape) - 1) * data.resolution
    xy = rng.uniform(data.origin, hi, size=(3000, 2))
    err = np.abs(_mujoco_heights(data, xy) - height_at(data, xy))
    assert err.max() < 1e-4, err.max()  # MuJoCo's own triangulation, so exact up to float32 normalisation


def test_mujoco_hfield_layout_and_flat_case() -> None:
    data = _mixed_grid()
    elev, size, pos = mujoco_hfield(data)
    assert elev.shape == data.hfield.shape[::-1] and elev.dtype == np.float32
    assert elev.min() == 0.0 and elev.max() == 1.0
    c, r = 7, 3  # MuJoCo vertex (row r along y, col c along x) reproduces hfield[c, r]
    assert pos[2] + elev[r, c] * size[2] == pytest.approx(float(data.hfield[c, r]), abs=1e-5)
    flat = single_tile_terrain("rough", difficulty=0.0, cfg=TerrainCfg(num_levels=1, num_cols=1, rough_height=(0, 0)),
                               rng=np.random.default_rng())                  # an all-zero heightfield
    felev, fsize, _ = mujoco_hfield(flat)
    assert (felev == 0.0).all() and fsize[2] > 0.0


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**16), shape=st.sampled_from([(7,), (3, 5), (2, 3, 4)]))
def test_torch_lookup_equals_numpy(seed: int, shape: tuple[int, ...]) -> None:
    data = _mixed_grid() if seed % 2 else single_tile_terrain("stairs_up", rng=np.random.default_rng(seed))
    gen = torch.Generator().manual_seed(seed)
    span = torch.tensor((np.array(data.hfield.shape) - 1) * data.resolution, dtype=torch.float32)
    xy = torch.tensor(data.origin, dtype=torch.float32) - 1.0 + (span + 2.0) * torch.rand(*shape, 2, generator=gen)
    hf, box = terrain_tensors(data)
    z = height_at_torch(hf, box, data.origin, data.resolution, xy)
    assert z.shape == shape and torch.isfinite(z).all()
    k = (xy.double().numpy() - np.array(data.origin)) / data.resolution
    clear = (np.abs(k - np.round(k)) > 1e-3).all(-1)  # float32 vs float64 may pick another cell on a lattice line
    np.testing.assert_allclose(z.numpy()[clear], height_at(data, xy.double().numpy())[clear], atol=2e-4)


def test_meshes_cover_the_terrain() -> None:
    data = _mixed_grid()
    mesh = terrain_mesh(data)
    rows, cols = data.hfield.shape
    assert len(mesh.vertices) == rows * cols + 8 * len(data.boxes)
    assert len(mesh.faces) == 2 * (rows - 1) * (cols - 1) + 12 * len(data.boxes)
    top = max(float(data.hfield.max()), float((data.boxes[:, 2] + data.boxes[:, 5]).max()))
    np.testing.assert_allclose(mesh.bounds[0], [*data.origin, data.hfield.min()], atol=1e-5)
    np.testing.assert_allclose(mesh.bounds[1], [data.origin[0] + (rows - 1) * 0.05,
                                                data.origin[1] + (cols - 1) * 0.05, top], atol=1e-5)  # fmt: skip
    assert (mesh.face_normals[: 2 * (rows - 1) * (cols - 1), 2] > 0).all()  # heightfield faces point up
    col = data.tile_types.index("stairs_down")
    tm = tile_mesh(data, 1, col)
    x_lo, x_hi, y_lo, y_hi = data.tile_bounds(1, col)
    np.testing.assert_allclose(tm.bounds[:, :2], [[x_lo, y_lo], [x_hi, y_hi]], atol=1e-5)
    assert tm.bounds[1, 2] == pytest.approx(data.tile_origins[1, col, 2], abs=1e-5)  # the top step is the centre


def test_all_kinds_build_and_spawn_on_the_ground() -> None:
    for kind in KINDS:
        data = single_tile_terrain(kind, difficulty=0.6, cfg=SMALL if kind not in ("linear_stairs", "ramp") else None,
                                   rng=np.random.default_rng(0))  # fmt: skip
        x, y, z = data.tile_origins[0, 0]
        assert z == pytest.approx(height_at(data, np.array([x, y])), abs=1e-6)
        assert not data.hfield.flags.writeable


def test_cutting_boxes_keeps_the_surface() -> None:
    """max_box_size cuts every terrain box into pieces of at most that side; the height function is unchanged."""
    def grid(size: float) -> TerrainData:
        return generate_terrain(TerrainCfg(num_levels=3, num_cols=8, max_box_size=size), rng=np.random.default_rng(3))

    whole, cut = grid(0.0), grid(1.0)
    assert len(cut.boxes) > len(whole.boxes)
    assert (cut.boxes[:, 3:5] <= 0.5 + 1e-6).all() and (whole.boxes[:, 3:5] > 0.5).any()
    np.testing.assert_array_equal(cut.box_raster, whole.box_raster)
    xy = np.random.default_rng(0).uniform(whole.origin, np.array(whole.origin) + 20.0, size=(5000, 2))
    np.testing.assert_array_equal(height_at(cut, xy), height_at(whole, xy))
    with pytest.raises(ValueError, match="max_box_size"):
        TerrainCfg(max_box_size=0.01)


def test_packed_height_lookup_is_bit_identical() -> None:
    """height_at_packed (one gather per point) equals height_at_torch everywhere, also outside the grid (clamped)."""
    data = _mixed_grid()
    hf, box = terrain_tensors(data)
    lo = torch.tensor(data.origin) - 1.0
    hi = torch.tensor(data.origin) + torch.tensor(data.hfield.shape) * data.resolution + 1.0
    xy = lo + (hi - lo) * torch.rand(4, 500, 2, generator=torch.Generator().manual_seed(0))   # [4, 500, 2]
    ref = height_at_torch(hf, box, data.origin, data.resolution, xy.clone())
    out = height_at_packed(pack_cells(hf, box), data.origin, data.resolution, xy.clone())
    assert out.shape == (4, 500) and torch.equal(out, ref)

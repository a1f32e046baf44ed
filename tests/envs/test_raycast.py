"""The height-function ray caster against MuJoCo's own ray casts on every training tile kind."""

from __future__ import annotations

import numpy as np
import torch
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from dwqpp.envs.quadruped import QuadrupedCfg, QuadrupedEnv
from dwqpp.envs.raycast import raycast_height_function
from dwqpp.envs.sensors import SensorCfg
from dwqpp.envs.terrain import TerrainCfg


def test_heightmap_rays_match_mujoco_rays() -> None:
    terrain = TerrainCfg(num_levels=3, num_cols=8, tile_size=4.0, border_size=1.0, platform_size=1.0)
    sensor = SensorCfg(rows=8, cols=12)                       # a dense pattern: better statistics
    env = QuadrupedEnv(QuadrupedCfg(num_envs=24, terrain=terrain, nthread=1, max_init_level=2, sensor=sensor,
                                    box_slots=None), seed=0)   # every box in MuJoCo's model, as the reference
    env.reset()
    ids = torch.arange(24)
    site = env.index.camera_site
    o = env.sim.site_pos()[ids, site]
    d = torch.einsum("nij,pj->npi", env.sim.site_mat(site)[ids], env.physics._rays)              # [24, P, 3]
    d_mj = env.sim.cast_rays(ids, o[:, None].expand_as(d), d)
    d_hm = raycast_height_function(o, d, env.terrain_height, max_range=3.0, step=0.05)
    hit_mj = (d_mj >= 0) & (d_mj <= 3.0)
    agree = hit_mj == (d_hm >= 0)                      # only rays ending within a march step of max_range differ
    assert agree.float().mean() > 0.99, f"hit/miss disagree on {(~agree).sum()} rays"
    both = hit_mj & (d_hm >= 0)
    err = (d_mj - d_hm)[both].abs()
    # grazing rays that dip below a step top for less than one marching step are the only disagreements
    assert (err < 0.01).float().mean() > 0.99, f"{(err >= 0.01).sum()} of {err.numel()} rays off by > 1 cm"
    # every hit is on the surface: at the hit the ray is not above the terrain, 2 mm before it is not below
    hit = d_hm >= 0
    p = o[:, None] + d_hm.clamp(min=0)[..., None] * d
    q = o[:, None] + (d_hm - 0.002).clamp(min=0)[..., None] * d
    assert (p[..., 2] - env.terrain_height(p[..., :2]))[hit].max() < 1e-3
    assert (q[..., 2] - env.terrain_height(q[..., :2]))[hit].min() > -1e-3


@settings(max_examples=20, deadline=None)
@given(z0=st.floats(0.2, 2.0), pitch=st.floats(0.2, 1.4), h=st.floats(-0.5, 0.15))
def test_flat_ground_hit_distance_is_exact(z0: float, pitch: float, h: float) -> None:
    """On z = h a ray from height z0 pitched down by theta hits at (z0 - h) / sin(theta)."""
    expected = (z0 - h) / np.sin(pitch)
    assume(expected < 9.5)                                                              # within max_range
    o = torch.tensor([[0.0, 0.0, z0]])
    d = torch.tensor([[[np.cos(pitch), 0.0, -np.sin(pitch)]]], dtype=torch.float32)
    dist = raycast_height_function(o, d, lambda xy: torch.full(xy.shape[:-1], h), max_range=10.0, step=0.05)
    assert abs(float(dist) - expected) < 1e-3


def test_miss_beyond_range_is_minus_one() -> None:
    o = torch.tensor([[0.0, 0.0, 1.0]])
    d = torch.tensor([[[1.0, 0.0, 0.0]]])                                                # horizontal: never hits
    assert float(raycast_height_function(o, d, lambda xy: torch.zeros(xy.shape[:-1]), 3.0)) == -1.0

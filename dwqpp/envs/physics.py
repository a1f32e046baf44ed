"""The simulation of N robots on one terrain and what can be read from it (dm_control's ``Physics``).

:class:`QuadrupedPhysics` builds the MuJoCo scene and its :class:`~dwqpp.envs.backend.SimBackend`, and answers the
questions the task asks: joint and foot states, contacts, the exact terrain height, a ray-cast scan of the
exteroceptive sensor in the body frame, and the terrain boxes each simulation holds (box_slots.py). It keeps no
episode state: that is the task's (task.py).
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor

from dwqpp.envs.backend import MujocoBatchBackend, SimBackend
from dwqpp.envs.box_slots import build_box_grid, select_boxes
from dwqpp.envs.config import QuadrupedCfg
from dwqpp.envs.observations import GRAVITY_WORLD
from dwqpp.envs.raycast import raycast_height_function
from dwqpp.envs.rotations import quat_to_matrix
from dwqpp.envs.scene import build_scene, sensor_pose_in_body
from dwqpp.envs.sensors import livox_rays, sensor_rays
from dwqpp.envs.terrain import TerrainData
from dwqpp.envs.terrain_height import height_at_packed, pack_cells


class QuadrupedPhysics:
    """N independent simulations of ``cfg.robot`` on ``terrain``, stepped natively; tensors on ``cfg.device``."""

    def __init__(self, cfg: QuadrupedCfg, terrain: TerrainData) -> None:
        dev = cfg.device
        self.cfg, self.terrain, self.device = cfg, terrain, dev
        slots = cfg.box_slots.slots if cfg.box_slots is not None else None
        model, index = build_scene(cfg.robot, terrain, cfg.physics, box_slots=slots)
        self.model, self.index = model, index
        if cfg.backend == "warp":
            from dwqpp.envs.warp_backend import WarpBackend  # optional extra: imports mujoco_warp on construction

            self.sim: SimBackend = WarpBackend(model, index, cfg.num_envs, cfg.physics.substeps, cfg.robot.kp,
                                               cfg.robot.kd, device=cfg.warp_device)
        else:
            self.sim = MujocoBatchBackend(
                model, index, cfg.num_envs, cfg.physics.substeps, cfg.nthread, cfg.robot.kp, cfg.robot.kd
            )
        f32 = {"dtype": torch.float32, "device": dev}
        self.q0 = torch.tensor(cfg.robot.default_pose, **f32)                           # [A] default joint pose
        self.jq = _as_index(index.joint_qpos, dev)                                      # a slice if contiguous
        self.jv = _as_index(index.joint_qvel, dev)
        self.gravity = torch.tensor(GRAVITY_WORLD, **f32)                               # [3]
        self._cells = pack_cells(torch.tensor(terrain.hfield, **f32),
                                 torch.tensor(terrain.box_raster, **f32))                # [R-1, C-1, 5]
        self._rays = sensor_rays(cfg.sensor).to(dev)                                    # [P, 3] sensor frame
        self.sensor_pose = torch.as_tensor(sensor_pose_in_body(model, index), **f32)    # [7] body frame
        self.tile_origins = torch.tensor(terrain.tile_origins, **f32)                   # [L, C, 3]
        self.boxes = torch.tensor(terrain.boxes, **f32)                                # [M, 6]
        self._box_grid = (build_box_grid(self.boxes, cfg.box_slots.window)             # [Gx, Gy, L] lists
                          if cfg.box_slots is not None else None)
        self._slot_xy = torch.full((cfg.num_envs, 2), float("inf"), device=dev)       # centre of each selection

    # ------------------------------------------------------------------------------------------------ readouts
    def terrain_height(self, xy: Tensor) -> Tensor:
        """Exact terrain height under world points xy [..., 2] -> [...]."""
        return height_at_packed(self._cells, self.terrain.origin, self.terrain.resolution, xy)

    def feet(self) -> Tensor:
        """[N, 4, 3] world foot positions."""
        return self.sim.site_pos()[:, self.index.foot_sites]

    def contacts(self) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """Touch sensors as bools: feet [N, 4], calves [N, 4], thighs [N, 4], trunk [N] (any trunk geom)."""
        sd = self.sim.sensordata()
        return (sd[:, self.index.sensor_foot] > 0, sd[:, self.index.sensor_calf] > 0,
                sd[:, self.index.sensor_thigh] > 0, (sd[:, self.index.sensor_trunk] > 0).any(-1))

    def scan(self, ids: Tensor, scan_count: Tensor) -> tuple[Tensor, Tensor]:
        """Ray-cast the exteroceptive sensor of robots ``ids`` [n] against the terrain only.

        ``scan_count`` [n]: scans each robot has taken (the Livox pattern rotates with it). Returns the hit points
        in the body frame at scan time [n, P, 3] (0 where no hit) and the hit mask [n, P].
        """
        site = self.index.camera_site
        o = self.sim.site_pos()[ids, site]                                           # [n, 3] world
        Rs = self.sim.site_mat(site)[ids]                                            # [n, 3, 3]
        sensor = self.cfg.sensor
        if sensor.kind == "livox":
            d_s = livox_rays(sensor.num_points, sensor.vfov_deg, scan_count)
        else:
            d_s = self._rays.expand(ids.numel(), -1, -1)                            # [n, P, 3]
        d_w = torch.einsum("nij,npj->npi", Rs, d_s)                                  # [n, P, 3]
        if sensor.raycast == "mujoco":
            dist = self.sim.cast_rays(ids, o[:, None].expand_as(d_w), d_w)            # [n, P]
        else:
            dist = raycast_height_function(o, d_w, self.terrain_height, sensor.max_range, sensor.march_step)
        valid = (dist >= 0) & (dist <= sensor.max_range)
        p_w = o[:, None] + dist.clamp(min=0)[..., None] * d_w                        # [n, P, 3]
        qpos = self.sim.qpos()[ids]
        Rb = quat_to_matrix(qpos[:, 3:7])                                            # [n, 3, 3]
        p_b = torch.einsum("nji,npj->npi", Rb, p_w - qpos[:, None, :3])             # R^T (p - x)
        return torch.where(valid[..., None], p_b, torch.zeros_like(p_b)), valid

    # ------------------------------------------------------------------------------------------------ state
    def refresh_boxes(self, ids: Tensor, xy: Tensor) -> Tensor | None:
        """Give robots ``ids`` the terrain boxes around ``xy`` [n, 2]; returns how many boxes in reach found no slot
        [n] (float), or None without box slots."""
        slots = self.cfg.box_slots
        if slots is None:
            return None
        centres, halfs, count = select_boxes(self.boxes, xy, slots.window, slots.slots, grid=self._box_grid)
        self.sim.set_boxes(ids, centres, halfs)
        self._slot_xy[ids] = xy
        return (count - slots.slots).clamp(min=0).float()

    def moved_from_boxes(self) -> Tensor:
        """Robots [n] farther than ``box_slots.refresh`` from the centre of their box selection (with box slots)."""
        assert self.cfg.box_slots is not None
        xy0 = self.sim.qpos()[:, :2]
        return ((xy0 - self._slot_xy).abs().amax(-1) > self.cfg.box_slots.refresh).nonzero().squeeze(-1)


def _as_index(idx: np.ndarray, device: torch.device) -> slice | Tensor:
    """An index array as a slice where it is a contiguous ascending range (a view instead of a gather)."""
    if len(idx) and (np.diff(idx) == 1).all():
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return torch.as_tensor(idx, device=device)

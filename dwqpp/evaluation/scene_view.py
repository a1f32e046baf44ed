# pyright: reportAttributeAccessIssue=false
# (mujoco is a C extension without type information)
"""The env's scene for viewing: a render model with every terrain box, the robot's geoms as meshes, body poses.

The env compiles its scene with per-simulation box slots (a collision device, box_slots.py); for pictures and
recordings :func:`render_model` compiles the same robot and terrain with every terrain box as a static geom, and
:class:`BodyPoses` runs MuJoCo's forward kinematics there from a robot's ``qpos``. :func:`robot_meshes` turns the
robot's geoms (MJCF primitives: boxes, spheres, capsules, cylinders, ellipsoids) into one trimesh per body, in the
body frame, for rerun (``recipes/play.py``).
"""

from __future__ import annotations

import dataclasses
from typing import cast

import numpy as np
import trimesh

from dwqpp.envs.terrain import GROUND_DEPTH


def render_model(env):
    """The scene of QuadrupedEnv ``env`` with every terrain box, lit and coloured for pictures (an MjModel).

    A heightfield that is flat wherever it shows (box terrain: 0 on the border, below the ground boxes elsewhere) is
    drawn at a quarter of its resolution: software rasterization of the full 441 x 441 grid took 128 of the 143 ms
    of a 480 x 360 frame (benchmarks/render.py).
    """
    import mujoco

    from dwqpp.envs.scene import TERRAIN_GROUP, build_scene

    c = env.cfg
    model, _ = build_scene(c.robot, _visual_terrain(env.terrain), c.physics, box_slots=None)
    model.vis.headlight.ambient[:] = 0.45
    model.vis.headlight.diffuse[:] = 0.65
    model.vis.headlight.specular[:] = 0.1
    terrain = model.geom_group == TERRAIN_GROUP
    hfield = model.geom_type == mujoco.mjtGeom.mjGEOM_HFIELD
    model.geom_rgba[terrain & hfield] = (0.50, 0.55, 0.60, 1.0)    # ground
    boxes = np.flatnonzero(terrain & ~hfield)                      # stair treads, obstacles: alternating shades,
    model.geom_rgba[boxes] = (0.80, 0.82, 0.85, 1.0)               # so that steps stand out under the headlight
    model.geom_rgba[boxes[1::2]] = (0.58, 0.63, 0.70, 1.0)
    model.geom_rgba[~terrain] = (0.95, 0.55, 0.20, 1.0)            # the robot
    return model


def _visual_terrain(terrain, stride: int = 4):
    """``terrain`` with its heightfield subsampled by ``stride`` when it only takes the values 0 and (hidden under
    the ground boxes) the ground depth, else as it is. The visible surface is the same but for the drop from the
    border to the ground depth at the tile's edge, which moves by less than one coarse cell (0.2 m)."""
    hf = terrain.hfield
    flat = bool(np.all((hf == 0.0) | (hf <= GROUND_DEPTH + 1e-6)))
    if not flat or (hf.shape[0] - 1) % stride or (hf.shape[1] - 1) % stride:
        return terrain
    return dataclasses.replace(terrain, hfield=np.ascontiguousarray(hf[::stride, ::stride]),
                               resolution=terrain.resolution * stride)


class BodyPoses:
    """Forward kinematics of one robot on a :func:`render_model`: world body positions and orientations."""

    def __init__(self, model) -> None:
        import mujoco

        self.model, self.data, self._mj = model, mujoco.MjData(model), mujoco

    def __call__(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """qpos [nq] -> body positions [nbody, 3] and rotation matrices [nbody, 3, 3] (world frame)."""
        self.data.qpos[:] = qpos
        self._mj.mj_kinematics(self.model, self.data)
        return self.data.xpos.copy(), self.data.xmat.reshape(-1, 3, 3).copy()


def robot_meshes(model, first_body: int) -> dict[int, trimesh.Trimesh]:
    """The visible geoms of bodies ``first_body``.. (the robot) as one mesh per body, in the body frame."""
    import mujoco

    G = mujoco.mjtGeom
    parts: dict[int, list[trimesh.Trimesh]] = {}
    for g in range(model.ngeom):
        b = int(model.geom_bodyid[g])
        if b < first_body or model.geom_rgba[g, 3] == 0:
            continue
        t, size = int(model.geom_type[g]), model.geom_size[g]
        if t == G.mjGEOM_BOX:
            m = trimesh.creation.box(extents=2 * size)
        elif t == G.mjGEOM_SPHERE:
            m = trimesh.creation.icosphere(subdivisions=2, radius=size[0])
        elif t == G.mjGEOM_CAPSULE:
            m = trimesh.creation.capsule(height=2 * size[1], radius=size[0], count=[12, 12])
        elif t == G.mjGEOM_CYLINDER:
            m = trimesh.creation.cylinder(radius=size[0], height=2 * size[1], sections=16)
        elif t == G.mjGEOM_ELLIPSOID:
            m = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
            m.apply_scale(size)
        else:                                        # planes, heightfields, meshes: not on the Go1 model
            continue
        pose = np.eye(4)
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, model.geom_quat[g])
        pose[:3, :3], pose[:3, 3] = rot.reshape(3, 3), model.geom_pos[g]
        m.apply_transform(pose)
        parts.setdefault(b, []).append(m)
    return {b: cast(trimesh.Trimesh, trimesh.util.concatenate(ms)) for b, ms in parts.items()}

"""A rerun recording of robots in a QuadrupedEnv: meshes of the terrain and the robots, the memory, height maps.

Entities: ``world/terrain`` (the terrain mesh), ``world/robots/<i>/<body>`` (each robot body's geoms as a mesh, with
its pose every step), ``world/memory`` (the exteroceptive memory in the world frame, red = fresh, blue = old),
``world/height/true`` and ``world/height/reconstructed`` (the 187-point height scan and h_tilde), and
``velocity/vx/{command,true,estimated}`` (robot 0). The blueprint opens on the 3-D view beside the velocity plots.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
import torch

from dwqpp import keys
from dwqpp.envs.rotations import quat_to_matrix
from dwqpp.envs.terrain import TerrainData
from dwqpp.envs.terrain_mesh import terrain_mesh
from dwqpp.evaluation.scene_view import BodyPoses, render_model, robot_meshes


def blueprint() -> rrb.Blueprint:
    """The 3-D scene on the left, the forward velocity (command, true, estimated) on the right."""
    return rrb.Blueprint(rrb.Horizontal(rrb.Spatial3DView(origin="world", name="scene"),
                                        rrb.TimeSeriesView(origin="velocity", name="forward velocity"),
                                        column_shares=[3, 1]), collapse_panels=True)


def log_robot_meshes(paths: Sequence[str], model, first_body: int) -> dict[int, str]:
    """Log the geoms of bodies ``first_body``.. of ``model`` as static meshes under each ``path/<body>`` (one robot
    per path); returns the entity name of each body (without the mjcf prefix), for :func:`log_robot_poses`."""
    names = {}
    for b, m in robot_meshes(model, first_body).items():
        names[b] = (model.body(b).name or f"body{b}").split("/")[-1]
        mesh = rr.Mesh3D(vertex_positions=np.asarray(m.vertices, np.float32),
                         triangle_indices=np.asarray(m.faces, np.uint32),
                         vertex_normals=np.asarray(m.vertex_normals, np.float32), albedo_factor=[0.95, 0.55, 0.2])
        for path in paths:
            rr.log(f"{path}/{names[b]}", mesh, static=True)
    return names


def log_robot_poses(path: str, names: dict[int, str], xpos: np.ndarray, xmat: np.ndarray) -> None:
    """Log each body's world pose (xpos [nbody, 3], xmat [nbody, 3, 3]) under ``path/<body>``."""
    for b, name in names.items():
        rr.log(f"{path}/{name}", rr.Transform3D(translation=xpos[b], mat3x3=xmat[b]))


class RerunLog:
    """Writes one recording of ``env``'s robots to ``path`` (and a viewer with ``spawn``)."""

    def __init__(self, env, terrain: TerrainData, path: Path | None, *, spawn: bool = False) -> None:
        rr.init("dwqpp_play", spawn=spawn, default_blueprint=blueprint())
        if path is not None:
            rr.save(str(path), default_blueprint=blueprint())
        self.env = env
        mesh = terrain_mesh(terrain)
        rr.log("world/terrain", rr.Mesh3D(vertex_positions=np.asarray(mesh.vertices, np.float32),
                                           triangle_indices=np.asarray(mesh.faces, np.uint32),
                                           albedo_factor=[0.6, 0.63, 0.67]), static=True)
        model = render_model(env)
        self.poses = BodyPoses(model)
        self.names = log_robot_meshes([f"world/robots/{i}" for i in range(env.cfg.num_envs)], model,
                                      env.index.trunk_body)

    def step(self, t: int, td) -> None:
        """Log step ``t``: body poses from the env's state, memory, height maps and velocities from ``td``."""
        env = self.env
        rr.set_time("step", sequence=t)
        qpos = env.sim.qpos()                                           # [N, nq]
        for i, q in enumerate(qpos.double().cpu().numpy()):
            log_robot_poses(f"world/robots/{i}", self.names, *self.poses(q))
        rot, pos = quat_to_matrix(qpos[:, 3:7]), qpos[:, :3]
        if keys.MEMORY_POINTS in td.keys():
            pts = torch.einsum("nij,npj->npi", rot, td[keys.MEMORY_POINTS]) + pos[:, None]
            mask = td[keys.MEMORY_MASK]
            age = td[keys.MEMORY_AGE][mask].numpy()
            colors = np.stack([np.clip(1 - age / 25, 0, 1), 0.3 * np.ones_like(age), np.clip(age / 25, 0, 1)], -1)
            rr.log("world/memory", rr.Points3D(pts[mask].numpy(), colors=colors, radii=0.01))
        off = env.observe.scan_xy
        yaw = torch.atan2(rot[:, 1, 0], rot[:, 0, 0])
        c, s = yaw.cos()[:, None], yaw.sin()[:, None]
        xy = torch.stack((c * off[:, 0] - s * off[:, 1], s * off[:, 0] + c * off[:, 1]), -1) + pos[:, None, :2]
        for name, key, colour in (("true", keys.HEIGHT_SCAN, [80, 200, 80]), ("reconstructed", keys.H_HAT,
                                                                           [230, 120, 40])):
            if key in td.keys():
                h = td[key] + pos[:, 2:3]
                rr.log(f"world/height/{name}", rr.Points3D(torch.cat([xy, h[..., None]], -1).reshape(-1, 3).numpy(),
                                                           colors=colour, radii=0.012))
        rr.log("velocity/vx/command", rr.Scalars(float(td[keys.COMMAND][0, 0])))
        rr.log("velocity/vx/true", rr.Scalars(float(td[keys.BASE_LIN_VEL][0, 0])))
        if keys.V_HAT in td.keys():
            rr.log("velocity/vx/estimated", rr.Scalars(float(td[keys.V_HAT][0, 0])))

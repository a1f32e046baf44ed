"""The env's observation TensorDict (the keys of :mod:`dwqpp.envs.layout`) from physics readouts and task state.

The paper's observation pipeline (memory, bias, delay, noise, history) runs on these keys in :mod:`dwqpp.transforms`;
here are the raw readouts: o^p at every substep, the privileged state, the height scan, the last sensor scan.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from torch import Tensor

from dwqpp import keys
from dwqpp.envs import layout
from dwqpp.envs.observations import all_finite, privileged_obs, proprio_obs
from dwqpp.envs.physics import QuadrupedPhysics
from dwqpp.envs.rotations import rotate_inverse, yaw_of
from dwqpp.envs.sensors import height_scan_offsets
from dwqpp.envs.task import LocomotionTask


class Observer:
    """Builds the observations of all robots or of some rows; holds the height-scan grid."""

    def __init__(self, physics: QuadrupedPhysics, task: LocomotionTask) -> None:
        self.physics, self.task = physics, task
        self.scan_xy = height_scan_offsets(task.cfg.height_scan).to(physics.device)      # [G, 2] body frame
        self._scan_xy_perp = torch.stack((-self.scan_xy[:, 1], self.scan_xy[:, 0]), -1)  # [G, 2] rotated +90 deg

    def __call__(self, qpos_s: Tensor, qvel_s: Tensor, rows: Tensor | None = None) -> TensorDictBase:
        """Observations of all robots, or of ``rows`` only (qpos_s [N, S, nq] / qvel_s [N, S, nv] are then those
        rows' states over the step's S substeps). Non-finite values are zeroed (they never reach a reward or loss)."""
        ph, task = self.physics, self.task
        r = slice(None) if rows is None else rows
        N, S = qpos_s.shape[:2]
        quat_s = qpos_s[..., 3:7]
        g_s = rotate_inverse(quat_s, ph.gravity.expand(N, S, 3))                      # [N, S, 3]
        omega_s = qvel_s[..., 3:6]
        q_rel_s = qpos_s[..., ph.jq] - ph.q0
        qd_s = qvel_s[..., ph.jv]
        commands, actions = task.commands[r], task.actions[r]
        cmd_s = commands[:, None].expand(-1, S, -1)
        act_s = actions[:, None].expand(-1, S, -1)
        prop_s = proprio_obs(omega_s, g_s, cmd_s, q_rel_s, qd_s, act_s)               # [N, S, 45]
        qpos, omega, g = qpos_s[:, -1], omega_s[:, -1], g_s[:, -1]
        quat = qpos[:, 3:7]
        v = rotate_inverse(quat, qvel_s[:, -1, 0:3])                                   # body frame (base_state)
        yaw = yaw_of(quat)
        c, s = yaw.cos()[:, None, None], yaw.sin()[:, None, None]                      # [N, 1, 1]
        # world xy of the yaw-rotated grid: (c*ox - s*oy, s*ox + c*oy) + p, as p + c*(ox, oy) + s*(-oy, ox)
        xy = torch.addcmul(qpos[:, None, :2], c, self.scan_xy).addcmul_(s, self._scan_xy_perp)   # [N, G, 2]
        height_scan = ph.terrain_height(xy) - qpos[:, 2:3]                            # [N, G]
        feet = ph.feet()[r]                                                            # [N, 4, 3]
        feet_b = rotate_inverse(quat[:, None].expand(-1, 4, -1), feet - qpos[:, None, :3])   # body frame
        contact = ph.sim.sensordata()[r][:, ph.index.sensor_foot] > 0
        priv = privileged_obs(v, omega, g, commands, q_rel_s[:, -1], qd_s[:, -1], actions, task.push[r],
                              feet_b, contact, task.physics_params[r])
        out = {     # prop_s, priv, height_scan and v are fresh tensors; the rest are views and are copied
            layout.PROPRIO: prop_s[:, -1].clone(),
            layout.PROPRIO_SUBSTEPS: prop_s,
            layout.IMU_QUAT: quat.clone(),
            layout.BASE_LIN_VEL: v,
            layout.PRIVILEGED: priv,
            layout.HEIGHT_SCAN: height_scan,
            layout.COMMAND_KEY: commands.clone(),
            keys.INFO: TensorDict({k: t[r].clone() for k, t in task.info.items()}, batch_size=[N]),
        }
        if task.cfg.camera:
            out |= {
                layout.POINTS: task.points[r].clone(),
                layout.POINTS_MASK: task.points_mask[r].clone(),
                layout.SENSOR_POSE: ph.sensor_pose.expand(N, -1).clone(),
                layout.SCAN_AGE: task.scan_age[r].clone(),
                layout.SCAN_TIME: task.scan_time[r].clone(),
            }
        td = TensorDict(out, batch_size=[N])
        floats = [val for val in td.values(True, True) if isinstance(val, Tensor) and val.is_floating_point()]
        if not all_finite(*floats):
            for key, val in td.items(True, True):
                if val.is_floating_point() and not torch.isfinite(val).all():   # never reaches a reward or a loss
                    td.set(key, torch.nan_to_num(val, nan=0.0, posinf=0.0, neginf=0.0))
        return td

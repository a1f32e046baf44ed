"""A small non-Go1 TorchRL env that emits the dwqpp observation keys (``dwqpp/envs/layout.py``).

A box glides at a constant height over a ground plane with a few box obstacles: the first three action entries set
its heading-frame velocity (vx, vy, yaw rate), roll and pitch wobble sinusoidally, a down-tilted ray fan scans the
world at ``scan_period`` control steps (per-robot phase) and 12 fake "joints" oscillate. Pure torch, vectorised.
"""

from __future__ import annotations

import math

import torch
from tensordict import TensorDict, TensorDictBase
from torch import Tensor
from torchrl.data import Binary, Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from dwqpp.envs import layout
from dwqpp.transforms.se3 import quat_to_matrix

BOXES = torch.tensor([  # world-frame obstacles: (x_lo, y_lo, z_lo, x_hi, y_hi, z_hi) [m]
    [0.8, -0.6, 0.0, 1.2, 0.6, 0.15], [-1.5, 0.5, 0.0, -0.9, 1.5, 0.25], [0.2, 1.2, 0.0, 1.6, 1.5, 0.10],
    [-0.4, -1.8, 0.0, 0.4, -1.2, 0.30], [2.0, -0.5, 0.0, 2.5, 2.0, 0.20],
])


def rpy_to_quat(roll: Tensor, pitch: Tensor, yaw: Tensor) -> Tensor:
    """q (w, x, y, z) of Rz(yaw) Ry(pitch) Rx(roll). [N] x 3 -> [N, 4]."""
    cr, sr, cp, sp, cy, sy = (torch.cos(roll / 2), torch.sin(roll / 2), torch.cos(pitch / 2), torch.sin(pitch / 2),
                              torch.cos(yaw / 2), torch.sin(yaw / 2))
    return torch.stack((cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                        cr * cp * sy - sr * sp * cy), dim=-1)


def cast_rays(origin: Tensor, dirs: Tensor, max_range: float) -> tuple[Tensor, Tensor]:
    """Nearest hit of rays with the plane z = 0 and BOXES. origin [M, 3], dirs [M, P, 3] unit -> dist [M, P], hit."""
    dz = dirs[..., 2]
    t = torch.where(dz < -1e-6, -origin[:, None, 2] / dz.clamp(max=-1e-6), torch.full_like(dz, math.inf))  # plane
    lo, hi = BOXES[:, :3].to(origin), BOXES[:, 3:].to(origin)                  # [B, 3]
    inv = 1.0 / torch.where(dirs.abs() < 1e-9, torch.full_like(dirs, 1e-9), dirs)  # [M, P, 3]
    t0 = (lo - origin[:, None, None]) * inv[:, :, None]                      # [M, P, B, 3] slab test
    t1 = (hi - origin[:, None, None]) * inv[:, :, None]
    near = torch.minimum(t0, t1).amax(-1)                                    # [M, P, B]
    far = torch.maximum(t0, t1).amin(-1)
    tb = torch.where((near <= far) & (near > 0), near, torch.full_like(near, math.inf)).amin(-1)  # [M, P]
    t = torch.minimum(t, tb)
    return torch.where(t < max_range, t, torch.zeros_like(t)), t < max_range


class ToyScanEnv(EnvBase):
    """Batched toy env: N gliding boxes with a ray-fan sensor; all rows share one ``torch.Generator``."""

    def __init__(self, num_envs: int = 4, rays: tuple[int, int] = (8, 4), scan_period: int = 5, substeps: int = 4,
                 control_dt: float = 0.02, max_steps: int = 30, generator: torch.Generator | None = None) -> None:
        super().__init__(batch_size=torch.Size([num_envs]), device="cpu")
        self.n, self.num_points, self.s = num_envs, rays[0] * rays[1], substeps
        self.scan_period, self.dt, self.max_steps = scan_period, control_dt, max_steps
        self.rng = generator if generator is not None else torch.Generator().manual_seed(0)
        yaw, pitch = torch.meshgrid(torch.linspace(-0.7, 0.7, rays[0]), torch.linspace(-0.4, 0.4, rays[1]),
                                    indexing="ij")
        d = torch.stack((pitch.cos() * yaw.cos(), pitch.cos() * yaw.sin(), pitch.sin()), -1).reshape(-1, 3)
        tilt = 0.6                                                               # sensor pitched down [rad]
        self.sensor_pose = torch.tensor([0.28, 0.0, 0.05, math.cos(tilt / 2), 0.0, math.sin(tilt / 2), 0.0])
        self.ray_dirs = d @ quat_to_matrix(self.sensor_pose[3:]).T                # [P, 3] body frame
        n, p, f = num_envs, self.num_points, layout.PROPRIO_DIM
        self.observation_spec = Composite(
            {layout.PROPRIO: Unbounded((n, f)), layout.PROPRIO_SUBSTEPS: Unbounded((n, substeps, f)),
             layout.POINTS: Unbounded((n, p, 3)), layout.POINTS_MASK: Binary(n=p, shape=(n, p), dtype=torch.bool),
             layout.SENSOR_POSE: Unbounded((n, 7)), layout.SCAN_AGE: Unbounded((n,), dtype=torch.int64),
             layout.SCAN_TIME: Unbounded((n,)), layout.IMU_QUAT: Unbounded((n, 4)),
             layout.BASE_LIN_VEL: Unbounded((n, 3)), layout.COMMAND_KEY: Unbounded((n, 3))}, shape=(n,))
        self.action_spec = Bounded(-1.0, 1.0, (n, layout.NUM_ACTIONS))
        self.reward_spec = Unbounded((n, 1))
        self.full_done_spec = Composite(
            {k: Categorical(2, (n, 1), dtype=torch.bool) for k in ("done", "terminated", "truncated")}, shape=(n,))
        z = torch.zeros
        self.st = {"pos": z(n, 3), "yaw": z(n), "t": z(n), "steps": z(n, dtype=torch.long), "limit": z(n),
                   "phase": z(n), "countdown": z(n, dtype=torch.long), "age": z(n, dtype=torch.long),
                   "scan_time": z(n), "points": z(n, p, 3), "mask": z(n, p, dtype=torch.bool),
                   "sub": z(n, substeps, f), "quat": z(n, 4), "vel": z(n, 3), "cmd": z(n, 3)}

    def _set_seed(self, seed: int | None) -> None:
        self.rng.manual_seed(0 if seed is None else seed)

    def _u(self, m: int, *shape: int) -> Tensor:
        return torch.rand(m, *shape, generator=self.rng)

    def _orientation(self, t: Tensor, yaw: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        ph = self.st["phase"]
        roll, pitch = 0.08 * torch.sin(3.0 * t + ph), 0.06 * torch.sin(2.0 * t + 2 * ph)
        rates = torch.stack((0.24 * torch.cos(3.0 * t + ph), 0.12 * torch.cos(2.0 * t + 2 * ph)), -1)
        return rpy_to_quat(roll, pitch, yaw), roll, rates

    def _proprio(self, quat: Tensor, rates: Tensor, wz: Tensor, t: Tensor, action: Tensor) -> Tensor:
        r = quat_to_matrix(quat)                                                # [N, 3, 3]
        j = torch.arange(12.0)
        q = 0.3 * torch.sin(9.4 * t[:, None] + 0.5 * j)                          # fake joints [rad]
        qd = 0.3 * 9.4 * torch.cos(9.4 * t[:, None] + 0.5 * j)
        o = torch.zeros(t.shape[0], layout.PROPRIO_DIM)
        o[:, layout.OMEGA] = torch.cat((rates, wz[:, None]), -1) * layout.ANG_VEL_SCALE
        o[:, layout.GRAVITY] = -r[:, 2, :]                                       # R^T (0, 0, -1)
        o[:, layout.COMMAND] = self.st["cmd"] * torch.tensor(layout.COMMAND_SCALE)
        o[:, layout.JOINT_POS] = q * layout.JOINT_POS_SCALE
        o[:, layout.JOINT_VEL] = qd * layout.JOINT_VEL_SCALE
        o[:, layout.LAST_ACTION] = action
        return o

    def _scan(self, rows: Tensor) -> None:
        idx = rows.nonzero().squeeze(-1)
        if idx.numel() == 0:
            return
        st = self.st
        r = quat_to_matrix(st["quat"][idx])                                      # [M, 3, 3]
        origin = st["pos"][idx] + r @ self.sensor_pose[:3]                       # [M, 3]
        dirs = self.ray_dirs @ r.mT                                              # [M, P, 3] world
        dist, hit = cast_rays(origin, dirs, max_range=4.0)
        pts_w = origin[:, None] + dist[..., None] * dirs
        pts_b = torch.bmm(pts_w - st["pos"][idx, None], r) * hit[..., None]      # body frame, 0 where missed
        st["points"][idx], st["mask"][idx] = pts_b, hit
        st["age"][idx], st["scan_time"][idx] = 0, st["t"][idx]
        st["countdown"][idx] = self.scan_period

    def _obs(self) -> TensorDict:
        st, n = self.st, self.n
        return TensorDict(
            {layout.PROPRIO: st["sub"][:, -1].clone(), layout.PROPRIO_SUBSTEPS: st["sub"].clone(),
             layout.POINTS: st["points"].clone(), layout.POINTS_MASK: st["mask"].clone(),
             layout.SENSOR_POSE: self.sensor_pose.expand(n, 7).clone(), layout.SCAN_AGE: st["age"].clone(),
             layout.SCAN_TIME: st["scan_time"].clone(), layout.IMU_QUAT: st["quat"].clone(),
             layout.BASE_LIN_VEL: st["vel"].clone(), layout.COMMAND_KEY: st["cmd"].clone()}, batch_size=[n])

    def _reset(self, tensordict: TensorDictBase | None, **kwargs: object) -> TensorDictBase:
        reset = None if tensordict is None else tensordict.get("_reset", None)
        rows = torch.ones(self.n, dtype=torch.bool) if reset is None else reset.reshape(self.n)
        idx, st = rows.nonzero().squeeze(-1), self.st
        m = idx.numel()
        st["pos"][idx] = torch.cat((4 * self._u(m, 2) - 2, torch.full((m, 1), 0.3)), -1)
        st["yaw"][idx] = (2 * self._u(m) - 1) * math.pi
        st["phase"][idx] = 2 * math.pi * self._u(m)
        st["limit"][idx] = self.max_steps * (0.5 + 0.5 * self._u(m))
        st["t"][idx], st["steps"][idx], st["cmd"][idx], st["vel"][idx] = 0.0, 0, 0.0, 0.0
        quat, _, rates = self._orientation(st["t"], st["yaw"])
        st["quat"][idx] = quat[idx]
        o = self._proprio(quat, rates, torch.zeros(self.n), st["t"], torch.zeros(self.n, 12))
        st["sub"][idx] = o[idx, None].expand(m, self.s, -1)
        self._scan(rows)                                                        # fresh scan at reset, then a
        st["countdown"][idx] = torch.randint(1, self.scan_period + 1, (m,), generator=self.rng)  # random phase
        out = self._obs()
        for k in ("done", "terminated", "truncated"):
            out.set(k, torch.zeros(self.n, 1, dtype=torch.bool))
        return out

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        st, a = self.st, tensordict.get("action").clamp(-1.0, 1.0)             # [N, 12]
        st["cmd"] = torch.stack((0.5 + 0.5 * a[:, 0], 0.3 * a[:, 1], a[:, 2]), -1)  # vx, vy [m/s], wz [rad/s]
        h = self.dt / self.s
        for i in range(self.s):                                                  # physics substeps
            st["t"] = st["t"] + h
            st["yaw"] = st["yaw"] + st["cmd"][:, 2] * h
            c, s = st["yaw"].cos(), st["yaw"].sin()
            vx, vy = st["cmd"][:, 0], st["cmd"][:, 1]
            v_world = torch.stack((c * vx - s * vy, s * vx + c * vy, torch.zeros_like(vx)), -1)
            st["pos"] = st["pos"] + v_world * h
            quat, _, rates = self._orientation(st["t"], st["yaw"])
            st["sub"][:, i] = self._proprio(quat, rates, st["cmd"][:, 2], st["t"], a)
        st["quat"] = quat
        st["vel"] = (quat_to_matrix(quat).mT @ v_world[..., None]).squeeze(-1)  # body frame
        st["steps"] += 1
        st["age"] += 1
        st["countdown"] -= 1
        self._scan(st["countdown"] <= 0)
        out = self._obs()
        terminated = (st["pos"][:, :2].abs() > 4.0).any(-1, keepdim=True)
        truncated = (st["steps"] >= st["limit"])[:, None]
        out.set("reward", st["cmd"][:, :1].clone())
        out.set("terminated", terminated).set("truncated", truncated).set("done", terminated | truncated)
        return out

"""Hierarchical exteroceptive memory o^{e,K}_t (DreamWaQ++ Eq. 2-3, Sec. Hierarchical Exteroceptive Memory).

The memory keeps the last K scans expressed in the *anchor* frame, the body frame at the time of the newest scan,
and the pose of the current body frame in it: position p (Euler integration of the body velocity, Eq. 3) and the
orientation R_a^T R_t from the IMU. When a new scan arrives (``scan_age == 0``) the stored scans are re-expressed in
the current frame, the new scan becomes slot 0 and the integration restarts from the identity, so a position error
only accumulates over the age of the scan it affects.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import torch
from tensordict import TensorDictBase
from torch import Tensor
from torchrl.data import Binary, Composite, Unbounded

from dwqpp import keys
from dwqpp.envs import layout
from dwqpp.transforms.base import ObsTransform
from dwqpp.transforms.se3 import quat_to_matrix


@dataclass(frozen=True, kw_only=True)
class MemoryCfg:
    """Exteroceptive memory (DreamWaQ++ Eq. 2-3)."""

    num_scans: int = 5                              # K, scans kept (10 Hz sensor, 50 Hz control)
    dt: float = 0.02                                # control period [s], Euler step of Eq. 3
    velocity_key: str = layout.BASE_LIN_VEL         # body-frame velocity v_t [m/s]: ground truth, "v_hat", any mix
    fallback_velocity_key: str | None = None        # used when velocity_key is absent (e.g. no policy wrote v_hat)
    quat_key: str = layout.IMU_QUAT                 # IMU orientation, world frame (w, x, y, z)
    points_key: str = layout.POINTS
    mask_key: str = layout.POINTS_MASK
    age_key: str = layout.SCAN_AGE
    out_points_key: str = keys.MEMORY_POINTS
    out_mask_key: str = keys.MEMORY_MASK
    out_age_key: str = keys.MEMORY_AGE

    def __post_init__(self) -> None:
        if not 1 <= self.num_scans <= 64:
            raise ValueError(f"num_scans (K) must be in [1, 64], got {self.num_scans}")
        if not 0.0 < self.dt <= 1.0:
            raise ValueError(f"dt must be in (0, 1] s, got {self.dt}")


class MemoryState(NamedTuple):
    """State of the memory; stored scans are in the anchor frame (body frame at the newest scan).

    Points are homogeneous (x, y, z, w) with w = 1 for a valid point and (0, 0, 0, 0) for a missed ray or an empty
    slot: one batched product then re-projects the valid points and keeps the others at exactly 0.
    """

    scans: Tensor       # [N, K, P, 4] homogeneous points [m], newest slot first
    age: Tensor         # [N, K] control steps since each scan was measured, 0 for empty slots
    q_anchor: Tensor    # [N, 4] IMU orientation at the newest scan (w, x, y, z)
    q_now: Tensor       # [N, 4] IMU orientation now
    p: Tensor           # [N, 3] current body origin in the anchor frame [m]

    @property
    def mask(self) -> Tensor:
        """[N, K, P] bool, False for missed rays and empty slots."""
        return self.scans[..., 3] > 0.5


def _homogeneous(points: Tensor, mask: Tensor) -> Tensor:
    """(x, y, z, 1) for valid points, 0 elsewhere. [M, P, 3], [M, P] -> [M, P, 4]."""
    w = mask[..., None].to(points.dtype)
    return torch.cat((points * w, w), dim=-1)


def _to_frame(scans: Tensor, r_rel: Tensor, p: Tensor) -> Tensor:
    """R^T (x - p) w for homogeneous rows: x_h @ [R; -p^T R]. [M, Q, 4], [M, 3, 3], [M, 3] -> [M, Q, 3]."""
    return torch.bmm(scans, torch.cat((r_rel, -(p[:, None] @ r_rel)), dim=1))


def memory_init(n: int, k: int, p: int, *, like: Tensor) -> MemoryState:
    """Empty memory of n robots, k slots of p points (all masked, identity pose), dtype/device of ``like``."""
    kw = {"dtype": like.dtype, "device": like.device}
    q = torch.zeros(n, 4, **kw)
    q[:, 0] = 1.0
    return MemoryState(scans=torch.zeros(n, k, p, 4, **kw), age=torch.zeros(n, k, **kw), q_anchor=q,
                       q_now=q.clone(), p=torch.zeros(n, 3, **kw))


def memory_reset(state: MemoryState, rows: Tensor, points: Tensor, mask: Tensor, scan_age: Tensor,
                 q: Tensor) -> MemoryState:
    """Start the memory of the ``rows`` [N] bool from the current scan (slot 0), others empty, pose identity.

    The scan is taken as measured in the current body frame (the env scans at reset, ``scan_age`` 0).
    """
    idx = rows.nonzero().squeeze(-1)                                          # [M]
    m, (_, k, P, _) = idx.numel(), state.scans.shape
    scans = state.scans.new_zeros(m, k, P, 4)
    scans[:, 0] = _homogeneous(points[idx], mask[idx])
    age = state.age.new_zeros(m, k)
    age[:, 0] = scan_age[idx].to(age.dtype)
    return MemoryState(
        scans=state.scans.index_copy(0, idx, scans),
        age=state.age.index_copy(0, idx, age),
        q_anchor=state.q_anchor.index_copy(0, idx, q[idx]),
        q_now=state.q_now.index_copy(0, idx, q[idx]),
        p=state.p.index_copy(0, idx, torch.zeros_like(state.p[idx])),
    )


def memory_step(state: MemoryState, points: Tensor, mask: Tensor, new_scan: Tensor, q: Tensor, v: Tensor,
                dt: float) -> MemoryState:
    """One control step of Eq. 3: p <- p + (R_a^T R_t) v_t dt, then push the scans of the ``new_scan`` rows.

    Args:
        state: memory before the step.
        points: [N, P, 3] latest scan, body frame at its measurement time (read only where ``new_scan``).
        mask: [N, P] bool validity of ``points``.
        new_scan: [N] bool, True where ``points`` was measured at this step (``scan_age == 0``).
        q: [N, 4] IMU orientation now, world frame (w, x, y, z).
        v: [N, 3] body-frame linear velocity over the step [m/s].
        dt: control period [s].

    Returns:
        The memory after the step; rows with a new scan are re-anchored on the current body frame.
    """
    r_rel = quat_to_matrix(state.q_anchor).mT @ quat_to_matrix(q)             # [N, 3, 3] body now -> anchor
    p = state.p + (r_rel @ v[..., None]).squeeze(-1) * dt                     # [N, 3] Euler step
    age = state.age + 1
    idx = new_scan.nonzero().squeeze(-1)                                      # [M] rows re-anchored now
    if idx.numel() == 0:
        return state._replace(age=age, q_now=q.clone(), p=p)
    m, (_, k, P, _) = idx.numel(), state.scans.shape
    old = state.scans[idx, : k - 1].reshape(m, (k - 1) * P, 4)                # [M, (K-1)*P, 4] anchor frame
    old = torch.cat((_to_frame(old, r_rel[idx], p[idx]), old[..., 3:]), dim=-1)  # Eq. 3: in the frame now
    pushed = torch.cat((_homogeneous(points[idx], mask[idx]), old), dim=1)       # [M, K*P, 4]
    age = age.index_copy(0, idx, torch.cat((torch.zeros_like(age[idx, :1]), age[idx, : k - 1]), dim=1))
    return MemoryState(
        scans=state.scans.index_copy(0, idx, pushed.reshape(m, k, P, 4)),
        age=age,
        q_anchor=state.q_anchor.index_copy(0, idx, q[idx]),
        q_now=q.clone(),
        p=p.index_copy(0, idx, torch.zeros_like(p[idx])),
    )


def memory_readout(state: MemoryState) -> tuple[Tensor, Tensor, Tensor]:
    """o^{e,K}_t = o^e_t ⊕ ô^e_{t-1} ⊕ ... (Eq. 2): every stored scan in the current body frame, newest first.

    Returns:
        points [N, K*P, 3] (0 where masked), mask [N, K*P] bool, age [N, K*P] control steps (0 where masked).
    """
    n, k, P, _ = state.scans.shape
    r_rel = quat_to_matrix(state.q_anchor).mT @ quat_to_matrix(state.q_now)  # [N, 3, 3]
    pts = _to_frame(state.scans.reshape(n, k * P, 4), r_rel, state.p)        # [N, K*P, 3]
    w = state.scans[..., 3]                                                   # [N, K, P] 1 valid, 0 not
    return pts, (w > 0.5).reshape(n, k * P), (w * state.age[:, :, None]).reshape(n, k * P)


class ExteroceptiveMemory(ObsTransform):
    """TorchRL wrapper of :func:`memory_step` / :func:`memory_readout`; owns the :class:`MemoryState` buffers.

    The velocity is read from the step output (``("next", velocity_key)``, e.g. ground truth) or, when absent
    there, from the input tensordict (a policy output such as ``"v_hat"`` estimated at t): forward Euler then.
    Not a randomiser: always on, in training and evaluation.
    """

    scans: Tensor                     # the MemoryState buffers (register_state)
    age: Tensor
    q_anchor: Tensor
    q_now: Tensor
    p: Tensor

    def __init__(self, cfg: MemoryCfg = MemoryCfg()) -> None:
        super().__init__(
            in_keys=[cfg.points_key, cfg.mask_key, cfg.age_key, cfg.quat_key, cfg.velocity_key,
                     *([cfg.fallback_velocity_key] if cfg.fallback_velocity_key else [])],
            out_keys=[cfg.out_points_key, cfg.out_mask_key, cfg.out_age_key],
        )
        self.cfg = cfg
        self.register_state(*MemoryState._fields)

    @property
    def state(self) -> MemoryState:
        """The current memory as a :class:`MemoryState` (views of the buffers)."""
        return MemoryState(*(getattr(self, f) for f in MemoryState._fields))

    def _store(self, state: MemoryState) -> None:
        for name, value in zip(MemoryState._fields, state, strict=True):
            setattr(self, name, value)

    def _write(self, td: TensorDictBase) -> TensorDictBase:
        pts, mask, age = memory_readout(self.state)                       # fresh tensors, no clone needed
        c = self.cfg
        td.set(c.out_points_key, pts).set(c.out_mask_key, mask).set(c.out_age_key, age)
        return td

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        c = self.cfg
        points = self.need(tensordict_reset, c.points_key)                        # [N, P, 3]
        n, P = points.shape[:2]
        rows, first = self.rows_to_reset(tensordict, points, self.scans)
        if first:                     # the first reset: check the env
            self._check_env(points, self.need(tensordict_reset, c.quat_key))
            self._store(memory_init(n, c.num_scans, P, like=points))
        self._store(memory_reset(self.state, rows, points, self.need(tensordict_reset, c.mask_key),
                                 self.need(tensordict_reset, c.age_key), self.need(tensordict_reset, c.quat_key)))
        return self._write(tensordict_reset)

    def _check_env(self, points: Tensor, quat: Tensor) -> None:
        c, name = self.cfg, type(self).__name__
        if points.dim() != 3 or points.shape[-1] != 3:
            raise ValueError(f"{name}: {c.points_key!r} must be [N, P, 3] points, got {tuple(points.shape)}")
        if tuple(quat.shape) != (points.shape[0], 4):
            raise ValueError(f"{name}: {c.quat_key!r} must be [N, 4] (w, x, y, z) quaternions, got {tuple(quat.shape)}")
        dt = self.env_dt()
        if dt is not None and abs(dt - c.dt) > 1e-9:
            raise ValueError(f"{name}: MemoryCfg.dt is {c.dt} s but the env's control period is {dt} s; set "
                             f"MemoryCfg(dt={dt})")

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        c = self.cfg
        v = next_tensordict.get(c.velocity_key, None)
        if v is None:
            v = tensordict.get(c.velocity_key, None)
        if v is None and c.fallback_velocity_key is not None:
            v = next_tensordict.get(c.fallback_velocity_key, None)
        if v is None:
            raise KeyError(f"ExteroceptiveMemory: velocity_key {c.velocity_key!r} is neither in the step output "
                           "nor in the input tensordict (set fallback_velocity_key to run without a policy)")
        nxt = next_tensordict
        self._store(memory_step(self.state, self.need(nxt, c.points_key), self.need(nxt, c.mask_key),
                                self.need(nxt, c.age_key) == 0, self.need(nxt, c.quat_key), v, c.dt))
        return self._write(next_tensordict)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        c = self.cfg
        pts = observation_spec[c.points_key]
        n, P = pts.shape[:-2], pts.shape[-2]
        shape = torch.Size((*n, c.num_scans * P))
        observation_spec[c.out_points_key] = Unbounded(torch.Size((*shape, 3)), dtype=pts.dtype, device=pts.device)
        observation_spec[c.out_mask_key] = Binary(n=shape[-1], shape=shape, dtype=torch.bool, device=pts.device)
        observation_spec[c.out_age_key] = Unbounded(shape, dtype=pts.dtype, device=pts.device)
        return observation_spec

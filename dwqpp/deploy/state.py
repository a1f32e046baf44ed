"""Numpy twins of the observation pipeline's stateful parts, for a robot's computer (numpy only).

All arrays are float32 unless said, batched over N robots (N = 1 on a robot). Conventions (docs/keys.md): quaternions
(w, x, y, z), the IMU orientation in the world frame; points in the body frame at the time of their scan, misses
masked and zero; the memory integrates the body-frame velocity with a forward Euler step of one control period.
"""

from __future__ import annotations

import numpy as np

ANG_VEL_SCALE, LIN_VEL_SCALE, JOINT_POS_SCALE, JOINT_VEL_SCALE = 0.25, 2.0, 1.0, 0.05   # envs/layout.py
COMMAND_SCALE = np.array([LIN_VEL_SCALE, LIN_VEL_SCALE, ANG_VEL_SCALE], np.float32)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """R(q) of (w, x, y, z) quaternions, normalised first. [..., 4] -> [..., 3, 3]."""
    q = q / np.maximum(np.linalg.norm(q, axis=-1, keepdims=True), 1e-12)
    w, x, y, z = np.moveaxis(q, -1, 0)
    r = np.stack((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
                  2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                  2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)), axis=-1)
    return r.reshape(*q.shape[:-1], 3, 3)


def proprio_observation(ang_vel: np.ndarray, quat: np.ndarray, command: np.ndarray, joint_pos: np.ndarray,
                        joint_vel: np.ndarray, last_action: np.ndarray, default_pose: np.ndarray) -> np.ndarray:
    """o^p = [omega * 0.25, g_body, c * (2, 2, 0.25), q - q_default, qd * 0.05, a_{t-1}] (envs/observations.py).

    ang_vel [N, 3] body-frame gyro [rad/s]; quat [N, 4] IMU orientation; command [N, 3] (vx, vy, yaw rate);
    joint_pos / joint_vel / last_action [N, 12] in the contract's joint order (last_action: the clamped action the
    robot executed); default_pose [12]. Returns [N, 45].
    """
    g = np.einsum("nji,j->ni", quat_to_matrix(quat), np.array([0.0, 0.0, -1.0], np.float32))   # R^T (0, 0, -1)
    return np.concatenate((ang_vel * ANG_VEL_SCALE, g, command * COMMAND_SCALE,
                           (joint_pos - default_pose) * JOINT_POS_SCALE, joint_vel * JOINT_VEL_SCALE, last_action),
                          axis=-1).astype(np.float32)


class ProprioHistoryNp:
    """o^{p,H}_t: the last H observations, newest last; a reset fills all H slots with the first observation."""

    def __init__(self, length: int = 5) -> None:
        if not 1 <= length <= 1000:
            raise ValueError(f"length (H) must be in [1, 1000], got {length}")
        self.length = length
        self.hist: np.ndarray | None = None          # [N, H, D]

    def reset(self, o: np.ndarray, rows: np.ndarray | None = None) -> np.ndarray:
        """Restart rows ``rows`` [N] bool (all when None) with H copies of o [N, D]; returns the history."""
        if self.hist is None or self.hist.shape[0] != o.shape[0]:
            self.hist = np.zeros((o.shape[0], self.length, o.shape[-1]), np.float32)
            rows = None
        sel = np.ones(o.shape[0], bool) if rows is None else rows
        self.hist[sel] = o[sel, None]
        return self.hist.copy()

    def push(self, o: np.ndarray) -> np.ndarray:
        """Append o [N, D] as the newest entry; returns [N, H, D]."""
        if self.hist is None:
            raise RuntimeError("ProprioHistoryNp.push before reset")
        self.hist = np.concatenate((self.hist[:, 1:], o[:, None].astype(np.float32)), axis=1)
        return self.hist.copy()


class ExteroceptiveMemoryNp:
    """The last K scans in the anchor frame (the body frame at the newest scan) and the body's pose in it (Eq. 2-3).

    Per control step: p <- p + (R_a^T R_t) v dt (v: the body-frame velocity, the policy's v_hat on the robot); a new
    scan re-expresses the stored ones in the current frame, becomes slot 0 and restarts p at 0. The readout gives
    every stored point in the current body frame, newest scan first, with its mask and age in control steps.
    """

    def __init__(self, num_scans: int = 5, dt: float = 0.02) -> None:
        if not 1 <= num_scans <= 64:
            raise ValueError(f"num_scans (K) must be in [1, 64], got {num_scans}")
        if not 0.0 < dt <= 1.0:
            raise ValueError(f"dt must be in (0, 1] s, got {dt}")
        self.k, self.dt = num_scans, dt
        self.scans: np.ndarray | None = None         # [N, K, P, 4] homogeneous, (0, 0, 0, 0) when masked
        self.age = self.q_anchor = self.q_now = self.p = np.zeros(0, np.float32)

    @staticmethod
    def _homogeneous(points: np.ndarray, mask: np.ndarray) -> np.ndarray:
        w = mask[..., None].astype(np.float32)
        return np.concatenate((points * w, w), axis=-1)

    @staticmethod
    def _to_frame(x: np.ndarray, r_rel: np.ndarray, p: np.ndarray) -> np.ndarray:
        """R^T (x - p) w for homogeneous rows: x_h @ [R; -p^T R]. [M, Q, 4], [M, 3, 3], [M, 3] -> [M, Q, 3]."""
        return x @ np.concatenate((r_rel, -(p[:, None] @ r_rel)), axis=1)

    def reset(self, points: np.ndarray, mask: np.ndarray, quat: np.ndarray, scan_age: np.ndarray | None = None,
              rows: np.ndarray | None = None) -> None:
        """Start rows ``rows`` (all when None) from the scan ``points`` [N, P, 3] / ``mask`` [N, P] measured now."""
        n, P = points.shape[:2]
        if self.scans is None or self.scans.shape[0] != n:
            self.scans = np.zeros((n, self.k, P, 4), np.float32)
            self.age = np.zeros((n, self.k), np.float32)
            self.q_anchor = np.tile(np.array([1.0, 0, 0, 0], np.float32), (n, 1))
            self.q_now, self.p = self.q_anchor.copy(), np.zeros((n, 3), np.float32)
            rows = None
        sel = np.ones(n, bool) if rows is None else rows
        self.scans[sel] = 0.0
        self.scans[sel, 0] = self._homogeneous(points[sel], mask[sel])
        self.age[sel] = 0.0
        self.age[sel, 0] = 0.0 if scan_age is None else scan_age[sel]
        self.q_anchor[sel], self.q_now[sel], self.p[sel] = quat[sel], quat[sel], 0.0

    def step(self, quat: np.ndarray, v: np.ndarray, points: np.ndarray | None = None, mask: np.ndarray | None = None,
             new_scan: np.ndarray | None = None) -> None:
        """One control step: the IMU orientation now [N, 4], the body velocity over the step [N, 3] and, for the
        rows of ``new_scan`` [N] bool, the scan measured now (points [N, P, 3], mask [N, P])."""
        if self.scans is None:
            raise RuntimeError("ExteroceptiveMemoryNp.step before reset")
        r_rel = np.swapaxes(quat_to_matrix(self.q_anchor), -1, -2) @ quat_to_matrix(quat)        # [N, 3, 3]
        self.p = (self.p + (r_rel @ v[..., None])[..., 0] * self.dt).astype(np.float32)
        self.age = self.age + 1
        self.q_now = quat.astype(np.float32).copy()
        if new_scan is None or points is None or mask is None or not new_scan.any():
            return
        idx = np.flatnonzero(new_scan)
        m, (_, k, P, _) = idx.size, self.scans.shape
        old = self.scans[idx, : k - 1].reshape(m, (k - 1) * P, 4)
        old = np.concatenate((self._to_frame(old, r_rel[idx], self.p[idx]), old[..., 3:]), axis=-1)
        pushed = np.concatenate((self._homogeneous(points[idx], mask[idx]), old), axis=1)
        self.scans[idx] = pushed.reshape(m, k, P, 4)
        self.age[idx] = np.concatenate((np.zeros((m, 1), np.float32), self.age[idx, : k - 1]), axis=1)
        self.q_anchor[idx], self.p[idx] = quat[idx], 0.0

    def readout(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Points [N, K*P, 3] in the current body frame (0 where masked), mask [N, K*P] bool, age [N, K*P]."""
        if self.scans is None:
            raise RuntimeError("ExteroceptiveMemoryNp.readout before reset")
        n, k, P, _ = self.scans.shape
        r_rel = np.swapaxes(quat_to_matrix(self.q_anchor), -1, -2) @ quat_to_matrix(self.q_now)
        pts = self._to_frame(self.scans.reshape(n, k * P, 4), r_rel, self.p)
        w = self.scans[..., 3]
        return pts.astype(np.float32), (w > 0.5).reshape(n, k * P), (w * self.age[:, :, None]).reshape(n, k * P)

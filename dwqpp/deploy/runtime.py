"""A robot-side runtime around an exported policy: raw sensor streams in, joint targets out (numpy + onnxruntime).

``Runtime(export_dir)`` reads ``contract.json`` and ``policy.onnx`` (``recipes/export.py``) and nothing of the
training code. Per control step (``contract["control_rate_hz"]``) :meth:`Runtime.step` takes joint positions and
velocities (contract joint order), the IMU orientation (w, x, y, z, world frame) and body angular velocity, the
command, and optionally the point cloud measured since the last step with its timestamp; it keeps the history and
the SE(3) memory (``state.py``, the training transforms' math), integrates the policy's v_hat, and returns the joint
targets q* = q_default + scale * clamp(a). Bad input never crashes it nor reaches a target (:class:`Faults`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dwqpp.deploy.state import ExteroceptiveMemoryNp, ProprioHistoryNp, proprio_observation

STALE_PERIODS = 2.0           # a memory without a new scan for this many sensor periods is emptied (contract)


@dataclass
class Faults:
    """What the last :meth:`Runtime.step` had to repair; all False / empty on clean input."""

    nonfinite: list[str] = field(default_factory=list)   # streams with NaN / inf, replaced by their last good value
    joints_out_of_range: bool = False                      # joint positions outside the MJCF range, clipped to it
    scan_rejected: str = ""                                # why a point cloud was dropped ("" when none was)
    memory_stale: bool = False                             # no scan for STALE_PERIODS sensor periods: memory empty
    policy_nonfinite: bool = False                         # the policy returned NaN / inf: zero action used

    @property
    def any(self) -> bool:
        return bool(self.nonfinite or self.joints_out_of_range or self.scan_rejected or self.memory_stale
                    or self.policy_nonfinite)


class Runtime:
    """One robot (or a batch of N) driven by an exported DreamWaQ++ or blind DreamWaQ policy.

    Args:
        export_dir: folder with ``contract.json`` and ``policy.onnx``.
        num_robots: N, the batch of every call.
        threads: onnxruntime's intra-op threads (1: one core, the latency figure of benchmarks/RESULTS.md).
    """

    def __init__(self, export_dir: str | Path, num_robots: int = 1, threads: int = 1) -> None:
        import onnxruntime as ort

        export_dir = Path(export_dir)
        c = json.loads((export_dir / "contract.json").read_text())
        if c.get("schema_version", 1) < 2:
            raise ValueError(f"{export_dir / 'contract.json'} has schema {c.get('schema_version', 1)}; re-export it "
                             "with recipes/export.py (the runtime needs schema 2: v_hat output, sensor numbers)")
        self.contract, self.n = c, num_robots
        opts = ort.SessionOptions()
        opts.intra_op_num_threads, opts.inter_op_num_threads = threads, 1
        self.policy = ort.InferenceSession(str(export_dir / "policy.onnx"), opts, providers=["CPUExecutionProvider"])
        self.inputs, self.outputs, self.dt = c["inputs"], list(c["outputs"]), 1.0 / c["control_rate_hz"]
        self.q0 = np.asarray(c["default_pose_rad"], np.float32)
        self.range = np.asarray(c["joint_range_rad"], np.float32)                     # [12, 2]
        self.scale, self.clip = float(c["action_scale"]), float(c["action_clip"])
        self.history = ProprioHistoryNp(c["observation"]["history_length"])
        e = c["exteroception"]
        self.extero = e is not None
        self.points_per_scan = e["points_per_scan"] if e else 0
        self.sensor_period = 1.0 / e["sensor_rate_hz"] if e else float("inf")
        self.memory = ExteroceptiveMemoryNp(e["memory_scans"], self.dt) if e else None
        self._good: dict[str, np.ndarray] = {}
        self.last_action = np.zeros((num_robots, 12), np.float32)
        self.v_hat = np.zeros((num_robots, 3), np.float32)
        self.last_scan_t = np.full(num_robots, -np.inf)
        self.started = False

    # ------------------------------------------------------------------------------------------------ inputs
    def _clean(self, name: str, x, shape: tuple[int, ...], faults: Faults, default: np.ndarray) -> np.ndarray:
        """``x`` as float32 of ``shape``; non-finite entries take the last good value (``default`` at first)."""
        a = np.asarray(x, np.float32).reshape(shape)
        bad = ~np.isfinite(a)
        if bad.any():
            faults.nonfinite.append(name)
            a = np.where(bad, self._good.get(name, default), a)
        self._good[name] = a
        return a

    def _scan(self, points, mask, t_scan, now: float, faults: Faults) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(points [N, P, 3], mask [N, P], new [N]) of an incoming point cloud, after the checks."""
        n, P = self.n, self.points_per_scan
        new = np.zeros(n, bool)
        if points is None:
            return np.zeros((n, P, 3), np.float32), np.zeros((n, P), bool), new
        pts = np.asarray(points, np.float32).reshape(n, P, 3)
        m = np.ones((n, P), bool) if mask is None else np.asarray(mask, bool).reshape(n, P)
        finite = np.isfinite(pts).all(-1)
        if not finite.all():
            faults.nonfinite.append("points")
            m = m & finite                                    # a non-finite point is a missed ray
        pts = np.where(m[..., None], pts, 0.0).astype(np.float32)
        t = np.broadcast_to(np.asarray(now if t_scan is None else t_scan, np.float64), (n,))
        back = ~(t > self.last_scan_t) | ~np.isfinite(t)
        if back.any():
            faults.scan_rejected = "timestamp not after the previous scan's (clock went back or repeated)"
        new = ~back
        self.last_scan_t = np.where(new, t, self.last_scan_t)
        return pts, m, new

    # ------------------------------------------------------------------------------------------------ step
    def step(self, joint_pos, joint_vel, quat, ang_vel, command, *, now: float, points=None, mask=None,
             scan_time: float | None = None) -> tuple[np.ndarray, Faults]:
        """Joint targets [N, 12] for this control step and what had to be repaired.

        ``points`` [N, P, 3] (body frame at scan time, the contract's ray order) with ``mask`` [N, P] is a scan
        measured since the last call, ``scan_time`` its timestamp (default ``now``) on the same clock as ``now``.
        The first call (or the first after :meth:`reset`) starts the history and the memory.
        """
        f = Faults()
        n = self.n
        q = self._clean("joint_pos", joint_pos, (n, 12), f, np.broadcast_to(self.q0, (n, 12)))
        qd = self._clean("joint_vel", joint_vel, (n, 12), f, np.zeros((n, 12), np.float32))
        identity = np.array([1.0, 0.0, 0.0, 0.0], np.float32)
        quat = self._clean("quat", quat, (n, 4), f, np.tile(identity, (n, 1)))
        zero_norm = np.linalg.norm(quat, axis=-1, keepdims=True) < 1e-6                # [N, 1]
        if zero_norm.any():
            f.nonfinite.append("quat (zero norm)")
            quat = np.where(zero_norm, identity, quat)
        w = self._clean("ang_vel", ang_vel, (n, 3), f, np.zeros((n, 3), np.float32))
        cmd = self._clean("command", command, (n, 3), f, np.zeros((n, 3), np.float32))
        lo, hi = self.range[:, 0], self.range[:, 1]
        if ((q < lo) | (q > hi)).any():
            f.joints_out_of_range = True
            q = np.clip(q, lo, hi)
        o = proprio_observation(w, quat, cmd, q, qd, self.last_action, self.q0)        # [N, 45]
        feeds = {}
        if self.memory is not None:
            pts, m, new = self._scan(points, mask, scan_time, now, f)
            if not self.started:
                self.memory.reset(pts, m & new[:, None], quat)
            else:
                self.memory.step(quat, self.v_hat, pts, m, new)
            stale = now - self.last_scan_t > STALE_PERIODS * self.sensor_period
            if stale.any() and self.memory.scans is not None:
                f.memory_stale = True
                self.memory.scans[stale] = 0.0                     # every point masked: missing exteroception
            mem_pts, mem_mask, _ = self.memory.readout()
            feeds = {self.inputs[2]: mem_pts, self.inputs[3]: mem_mask}
        hist = self.history.push(o) if self.started else self.history.reset(o)
        self.started = True
        out = self.policy.run(self.outputs, {self.inputs[0]: o, self.inputs[1]: hist, **feeds})
        action, v_hat = np.asarray(out[0], np.float32), np.asarray(out[1], np.float32)   # [N, 12], [N, 3]
        if not (np.isfinite(action).all() and np.isfinite(v_hat).all()):
            f.policy_nonfinite = True
            action, v_hat = np.nan_to_num(action, nan=0.0, posinf=0.0, neginf=0.0), np.zeros_like(v_hat)
        a = np.clip(action, -self.clip, self.clip) if self.clip > 0 else action
        self.last_action, self.v_hat = a.astype(np.float32), v_hat.astype(np.float32)
        return np.nan_to_num(self.q0 + self.scale * a).astype(np.float32), f

    def reset(self) -> None:
        """Forget the history, the memory and the last action (a new episode: the next step starts them)."""
        self.started = False
        self.last_action[:] = 0.0
        self.v_hat[:] = 0.0
        self.last_scan_t[:] = -np.inf
        self._good.clear()

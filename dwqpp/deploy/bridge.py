"""A sim-to-sim bridge: the deployment runtime driving a MuJoCo model of its own, with nothing of ``dwqpp.envs``.

:class:`Bridge` loads a robot MJCF by path (its actuators become torque motors), adds a course (flat ground, a
stair flight, a slope) and runs the robot the way a real one runs: a 200 Hz PD loop computed here from the policy's
joint targets (the contract's kp, kd and torque limits), sensors read from the simulation (joint states through a
joint-name map, the base orientation and gyro as an IMU), and its own ray casts for the depth sensor at the
contract's pose and ray pattern. :func:`perturbed` gives the robustness variant: trunk mass +20 %, armature x2,
friction 0.6, the CG solver and a 2.5 ms timestep.
"""
# pyright: reportAttributeAccessIssue=false
# (mujoco is a C extension without type information)

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dwqpp.deploy.runtime import Runtime
from dwqpp.deploy.state import quat_to_matrix

COURSES = ("flat", "stairs", "slope")


@dataclass(frozen=True, kw_only=True)
class Course:
    """What the robot walks and when it has made it: ``goal_x`` [m] ahead of the spawn within ``goal_s`` [s]."""

    name: str
    seconds: float
    vx: float = 0.5                       # forward command [m/s]
    goal_x: float | None = None           # None: success = no fall for ``seconds``
    goal_s: float = 10.0
    rise: float = 0.10                    # stairs: 10 steps of this rise and 0.3 m treads from 1 m ahead
    slope_deg: float = 12.0               # slope: a ramp from 1 m ahead over 3 m


def course(name: str, *, rise: float = 0.10, seconds: float | None = None) -> Course:
    """``flat`` (20 s at 0.5 m/s), ``stairs`` (the evaluation's flight: 0.6 m/s, last step within 10 s), ``slope``."""
    if name == "flat":
        return Course(name="flat", seconds=seconds or 20.0)
    if name == "stairs":
        return Course(name="stairs", seconds=seconds or 10.0, vx=0.6, goal_x=1.0 + 9 * 0.3 + 0.15, rise=rise)
    if name == "slope":
        return Course(name="slope", seconds=seconds or 12.0, goal_x=4.5, goal_s=12.0)
    raise ValueError(f"course must be one of {COURSES}, got {name!r}")


def build_model(mjcf: str, c: Course, *, perturb: bool = False, simulator: dict | None = None):
    """The robot of ``mjcf`` (root body ``trunk``, free-floating, torque motors) on course ``c``; an MjModel.

    ``simulator``: the contract's ``simulator`` entry (timestep, solver iterations, friction cone of training);
    without it, the MJCF's options. ``perturb`` then changes the solver (CG) and the timestep (2.5 ms).
    """
    import mujoco

    spec = mujoco.MjSpec.from_file(mjcf)
    for a in spec.actuators:
        lo, hi = a.forcerange
        a.set_to_motor()
        a.ctrlrange, a.ctrllimited = [lo, hi], True
    spec.body("trunk").add_freejoint()
    w = spec.worldbody
    w.add_light(pos=[0, 0, 4], dir=[0, 0, -1])
    w.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[60, 60, 0.1], group=0, rgba=[0.5, 0.55, 0.6, 1])
    if c.name == "stairs":
        for k in range(10):                                   # step k: top at (k+1) rise, from 1 + 0.3 k to the end
            x0, top = 1.0 + 0.3 * k, (k + 1) * c.rise
            w.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[(12.0 - x0) / 2, 3.0, top / 2],
                       pos=[(x0 + 12.0) / 2, 0, top / 2], group=0)
    elif c.name == "slope":
        th = np.deg2rad(c.slope_deg)
        w.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[1.5 / np.cos(th), 3.0, 0.01],
                   pos=[2.5, 0, 1.5 * np.tan(th) - 0.01], euler=[0, -th, 0], group=0)
        w.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[4.0, 3.0, 3.0 * np.tan(th) / 2],
                   pos=[8.0, 0, 3.0 * np.tan(th) / 2], group=0)
    if simulator is not None:
        spec.option.timestep = simulator["timestep_s"]
        spec.option.iterations, spec.option.ls_iterations = simulator["solver_iterations"], simulator["ls_iterations"]
        spec.option.cone = getattr(mujoco.mjtCone, f"mjCONE_{simulator['cone'].upper()}")
    if perturb:
        spec.option.timestep = 0.0025
    model = spec.compile()
    if perturb:
        trunk = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "trunk")
        model.body_mass[trunk] *= 1.2
        model.dof_armature[6:] *= 2.0
        model.geom_friction[:, 0] = 0.6
        model.opt.solver = mujoco.mjtSolver.mjSOL_CG
    return model


class Bridge:
    """One robot of ``model`` driven by ``runtime``; :meth:`run` walks a course and returns its figures."""

    def __init__(self, model, runtime: Runtime, joint_map: dict[str, str] | None = None) -> None:
        import mujoco

        self.mj, self.model, self.rt = mujoco, model, runtime
        self.data = mujoco.MjData(model)
        c = runtime.contract
        names = [joint_map.get(j, j) if joint_map else j for j in c["joint_order"]]
        jid = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names]
        missing = [n for n, j in zip(names, jid, strict=True) if j < 0]
        if missing:
            raise ValueError(f"the model has no joint {missing[0]!r}: give a joint map from the contract's "
                             "joint_order to the model's joint names")
        self.qadr = np.array([model.jnt_qposadr[j] for j in jid])
        self.vadr = np.array([model.jnt_dofadr[j] for j in jid])
        act_joint = {int(model.actuator_trnid[a, 0]): a for a in range(model.nu)}
        self.act = np.array([act_joint[j] for j in jid])
        self.kp, self.kd = c["kp"], c["kd"]
        self.tau_max = np.asarray(c["torque_limits_nm"])
        self.trunk = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "trunk")
        e = c["exteroception"]
        if e is not None:
            pose = np.asarray(e["sensor_pose_in_body"])
            self.s_pos, self.s_rot = pose[:3], quat_to_matrix(pose[3:].astype(np.float32)).astype(np.float64)
            self.rays = np.asarray(e["ray_directions_in_sensor_frame"], np.float64)    # [P, 3]
            self.max_range = e["max_range_m"]
            self.scan_every = round(c["control_rate_hz"] / e["sensor_rate_hz"])
        self.pd_steps = max(1, round((1.0 / c["pd_rate_hz"]) / model.opt.timestep))
        self.substeps = round(c["pd_rate_hz"] / c["control_rate_hz"])
        self.qpos_log: list[np.ndarray] = []            # last run, per control step: qpos [nq]
        self.vx_log: list[float] = []                   # and the body-frame forward velocity [m/s]

    def _scan(self) -> tuple[np.ndarray, np.ndarray]:
        """Ray casts against the world's geoms (group 0): points in the body frame [P, 3] and hits [P]."""
        d = self.data
        R, x = d.xmat[self.trunk].reshape(3, 3), d.xpos[self.trunk]
        o = x + R @ self.s_pos
        dirs = (R @ self.s_rot @ self.rays.T).T                                   # [P, 3] world
        groups = np.array([1, 0, 0, 0, 0, 0], np.uint8)
        geom = np.zeros(1, np.int32)
        dist = np.array([self.mj.mj_ray(self.model, d, o, v, groups, 1, self.trunk, geom) for v in dirs])
        hit = (dist >= 0) & (dist <= self.max_range)
        pts = (R.T @ (o + np.clip(dist, 0, None)[:, None] * dirs - x).T).T
        return np.where(hit[:, None], pts, 0.0).astype(np.float32), hit

    def run(self, c: Course, *, vx: float | None = None, y0: float = 0.0, yaw0: float = 0.0,
            joint_noise: float = 0.0, seed: int = 0) -> dict:
        """Walk course ``c`` from (0, y0) heading yaw0 [rad], joints at the default pose + N(0, joint_noise^2)
        [rad] (drawn from ``seed``), with forward command ``vx`` (default: the course's); success, fall, tracking
        error."""
        mj, m, d, rt = self.mj, self.model, self.data, self.rt
        vx = c.vx if vx is None else vx
        rng = np.random.default_rng(seed)
        mj.mj_resetData(m, d)
        d.qpos[:3] = [0.0, y0, 0.35]
        d.qpos[3:7] = [np.cos(yaw0 / 2), 0, 0, np.sin(yaw0 / 2)]
        d.qpos[self.qadr] = rt.q0 + joint_noise * rng.standard_normal(12)
        mj.mj_forward(m, d)
        rt.reset()
        dt = rt.dt
        steps, fell, reached, err = round(c.seconds / dt), False, None, []
        self.qpos_log, self.vx_log = [], []
        for k in range(steps):
            quat = d.qpos[3:7].copy()
            yaw = np.arctan2(2 * (quat[0] * quat[3] + quat[1] * quat[2]), 1 - 2 * (quat[2] ** 2 + quat[3] ** 2))
            cmd = np.array([[vx, 0.0, float(np.clip(-0.5 * yaw, -1, 1))]], np.float32)
            pts = mask = None
            if rt.extero and k % self.scan_every == 0:
                p, h = self._scan()
                pts, mask = p[None], h[None]
            q_star, _ = rt.step(d.qpos[self.qadr][None], d.qvel[self.vadr][None], quat[None], d.qvel[3:6][None],
                                cmd, now=k * dt, points=pts, mask=mask)
            for _ in range(self.substeps):                                           # the 200 Hz PD loop
                tau = self.kp * (q_star[0] - d.qpos[self.qadr]) - self.kd * d.qvel[self.vadr]
                d.ctrl[self.act] = np.clip(tau, -self.tau_max, self.tau_max)
                for _ in range(self.pd_steps):
                    mj.mj_step(m, d)
            R = quat_to_matrix(d.qpos[3:7].astype(np.float32))
            v_body = R.T @ d.qvel[:3]
            err.append(abs(float(v_body[0]) - vx))
            self.qpos_log.append(d.qpos.copy())
            self.vx_log.append(float(v_body[0]))
            if R[2, 2] < np.cos(1.0) or not np.isfinite(d.qpos).all():              # tilt past 1 rad: a fall
                fell = True
                break
            if c.goal_x is not None and reached is None and d.qpos[0] >= c.goal_x:
                reached = (k + 1) * dt
        success = (not fell) if c.goal_x is None else (reached is not None and reached <= c.goal_s)
        return {"success": bool(success), "fell": fell, "goal_time_s": reached,
                "track_err_x": float(np.mean(err)) if err else float("nan"), "final_x": float(d.qpos[0])}

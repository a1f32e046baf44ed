# pyright: reportAttributeAccessIssue=false, reportOptionalMemberAccess=false
# (mujoco is a C extension without type information; mjcf elements get their attributes at run time)
"""MuJoCo Warp backend: the N simulations as N worlds of one ``mujoco_warp`` model, state on the device as torch.

Behind the same :class:`~dwqpp.envs.backend.SimBackend` interface as :class:`~dwqpp.envs.backend.MujocoBatchBackend`.
``mjw.put_model`` / ``mjw.put_data(nworld=N)`` hold the scene on a Warp device (``"cpu"``, or ``"cuda"`` on an NVIDIA
GPU); every readout is a ``wp.to_torch`` view of the Warp arrays (zero copy, same device), cloned so that callers get
a snapshot as from the CPU backend; nothing goes through the host per step except one scalar (did any world blow up).

Per-robot randomization uses MuJoCo Warp's batched model fields: a field whose spec starts with ``*`` is allocated with
a leading dimension given by ``put_model(batch_sizes=...)`` and every kernel reads row ``worldid % shape[0]``. The
fields :meth:`WarpBackend.set_physics` and :meth:`WarpBackend.set_boxes` write get N rows, as do the constants that
``mjw.set_const`` derives from them (subtree mass, inverse weights; ``MujocoBatchBackend`` runs ``mj_setConst``).

Terrain box slots: MuJoCo Warp poses geoms of the world body once (``put_data``), not in every kinematics pass, so
:meth:`WarpBackend.set_boxes` writes the slots' ``geom_xpos`` along with their per-world pose, size and bounds.

Differences from the CPU backend (``tests/envs/test_warp_backend.py`` measures them):

- MuJoCo Warp computes in float32 (MuJoCo in float64) with its own solver and collision code. On box terrain the
  trajectories agree to ~1e-5 rad over 100 control steps. With the preset's 4 Newton iterations the two solvers stop
  at different iterates when feet slide (1e-2 rad after pushes; 10 iterations: 1e-6).
- Heightfield collisions: MuJoCo Warp keeps only a few of the per-prism contacts of a geom-heightfield pair, MuJoCo
  keeps all of them, so on heightfield tiles (rough, slopes, pyramid stairs up) forces differ from the first
  touchdown (5e-2 rad on a slope over 100 steps).
- ``mjDSBL_MIDPHASE`` is unsupported by MuJoCo Warp and is cleared on the backend's copy of the model: its collision
  broadphase (all pairs or sweep-and-prune over the per-world ``geom_aabb``) has no compile-time bounding-volume
  hierarchy that per-world box poses could make stale, which is what the flag guards against in ``scene.py``.
- A world whose state went non-finite (or beyond MuJoCo's 1e10 bound) is restored to ``qpos0`` at the end of the
  control step, where MuJoCo resets it at the failing substep; both report it in the same [N] flag and the task
  resets the robot.
- ``forward`` and ``set_const`` in MuJoCo Warp run on every world (no per-world mask): :meth:`reset` and
  :meth:`set_physics` recompute the derived quantities of all worlds from their current state (``set_const``: about
  nv + 6 nbody solves with M). That changes no trajectory (the next ``mjw.step`` recomputes them from qpos / qvel and
  the warm start is left alone; tested bit for bit), only what the readouts of the other robots show until then
  (their kinematics at the current instead of the previous substep).
- Not run on a GPU yet: the CUDA path (Warp on torch's current stream, CUDA-graph capture) is untested.
"""

from __future__ import annotations

import copy
from contextlib import AbstractContextManager
from types import ModuleType

import mujoco
import torch
from torch import Tensor

from dwqpp.envs.rotations import quat_to_matrix
from dwqpp.envs.scene import TERRAIN_GROUP, SceneIndex

MAXVAL = 1e10          # MuJoCo's mjMAXVAL: a larger |qpos|, |qvel| or |qacc| counts as diverged ("huge value")
# per-world model fields: those set_physics / set_boxes write and those mjw.set_const derives from them
PHYSICS_FIELDS = ("body_mass", "body_ipos", "body_subtreemass", "body_invweight0", "dof_invweight0",
                  "actuator_gainprm", "actuator_biasprm", "actuator_acc0", "geom_friction")
BOX_FIELDS = ("geom_pos", "geom_size", "geom_aabb", "geom_rbound")


def import_mujoco_warp() -> tuple[ModuleType, ModuleType]:
    """``(warp, mujoco_warp)``, imported on first use; a clear error where the optional extra is missing."""
    try:
        import mujoco_warp as mjw
        import warp as wp
    except ImportError as e:
        raise ImportError('the "warp" backend needs MuJoCo Warp and NVIDIA Warp: pip install -e ".[gpu]" '
                          f"({e})") from e
    return wp, mjw


def warp_model(model: mujoco.MjModel) -> mujoco.MjModel:
    """A copy of ``model`` with the options MuJoCo Warp rejects switched off (only ``mjDSBL_MIDPHASE``, see above)."""
    m = copy.copy(model)
    m.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_MIDPHASE)
    return m


class WarpBackend:
    """``mujoco_warp`` backend: one world per robot, per-world model fields, torch views of the device state.

    Args:
        model: the compiled scene (robot + terrain); not modified.
        index: name lookups of the scene.
        num_envs: N.
        substeps: physics steps per control step.
        kp, kd: nominal PD gains (randomization scales them).
        device: Warp device, ``"cpu"`` or ``"cuda"`` / ``"cuda:K"``; torch tensors live on the same device.
        graph: replay the substeps of a control step as one captured Warp graph (CUDA graph on a GPU, Warp's
            recorded replay on the CPU) instead of launching every kernel from Python.
        nconmax, njmax: MuJoCo Warp's contact / constraint capacity per world (None: its own heuristics); an
            overflow is printed by MuJoCo Warp and drops contacts, raise them then.
    """

    def __init__(self, model: mujoco.MjModel, index: SceneIndex, num_envs: int, substeps: int, kp: float, kd: float,
                 device: str = "cpu", graph: bool = True, nconmax: int | None = None,
                 njmax: int | None = None) -> None:
        wp, mjw = import_mujoco_warp()
        self._wp, self._mjw = wp, mjw
        self.model = warp_model(model)
        self.index = index
        self.num_envs = N = num_envs
        self.substeps = S = substeps
        self._kp, self._kd = kp, kd
        wp.init()
        self._wdev = wp.get_device(device)
        self.device = torch.device(wp.device_to_torch(self._wdev))
        batched = PHYSICS_FIELDS + (BOX_FIELDS if len(index.box_slots) else ())
        with wp.ScopedDevice(self._wdev):
            mjd = mujoco.MjData(self.model)
            mujoco.mj_forward(self.model, mjd)
            self.m = mjw.put_model(self.model, batch_sizes=dict.fromkeys(batched, N))
            # MuJoCo also runs out of its 4 Newton iterations routinely: not worth a print per step
            self.m.opt.warn_overflow &= ~int(mjw.OverflowType.ITERATIONS | mjw.OverflowType.LS_ITERATIONS)
            self.d = mjw.put_data(self.model, mjd, nworld=N, nconmax=nconmax, njmax=njmax)
            self._rec_qpos = wp.zeros((S, N, self.model.nq), dtype=float)        # substep records
            self._rec_qvel = wp.zeros((S, N, self.model.nv), dtype=float)
        t = wp.to_torch
        d, m = self.d, self.m
        self._qpos, self._qvel, self._qacc = t(d.qpos), t(d.qvel), t(d.qacc)     # live [N, nq], [N, nv] views
        self._ctrl = t(d.ctrl)
        self._site_xpos = t(d.site_xpos)                                       # [N, nsite, 3]
        mat = hasattr(d, "site_xmat")       # mujoco-warp 4.0 keeps site frames as matrices, 4.1 as quaternions (wxyz)
        self._site_xmat = t(d.site_xmat) if mat else None                      # [N, nsite, 3, 3]
        self._site_xquat = None if mat else t(d.site_xquat)                    # [N, nsite, 4]
        self._xpos = t(d.xpos)                                                 # [N, nbody, 3]
        self._sensordata, self._act_force = t(d.sensordata), t(d.actuator_force)
        self._rq, self._rv = t(self._rec_qpos), t(self._rec_qvel)              # [S, N, nq], [S, N, nv]
        self._mass, self._ipos = t(m.body_mass), t(m.body_ipos)                 # [N, nbody], [N, nbody, 3]
        self._gain, self._bias = t(m.actuator_gainprm), t(m.actuator_biasprm)  # [N, nu, 10]
        self._friction = t(m.geom_friction)                                    # [N, ngeom, 3]
        if len(index.box_slots):
            self._geom_pos, self._geom_size = t(m.geom_pos), t(m.geom_size)     # [N, ngeom, 3]
            self._geom_aabb, self._geom_rbound = t(m.geom_aabb), t(m.geom_rbound)   # [N, ngeom, 2, 3], [N, ngeom]
            self._geom_xpos = t(d.geom_xpos)                                   # [N, ngeom, 3]; slots: world frame
        dev = self.device
        self._act = torch.as_tensor(index.actuators, device=dev)
        self._robot_geoms = torch.as_tensor(index.robot_geoms, device=dev)
        self._slots = torch.as_tensor(index.box_slots, device=dev)
        self._jq = torch.as_tensor(index.joint_qpos, device=dev)
        self._mass0 = float(model.body_mass[index.trunk_body])
        self._ipos0 = torch.as_tensor(model.body_ipos[index.trunk_body], dtype=torch.float32, device=dev)
        self._reset_mask = torch.zeros(N, dtype=torch.bool, device=dev)
        self._wp_reset_mask = wp.from_torch(self._reset_mask)                   # shares the mask's memory
        from mujoco_warp._src.types import vec6  # the ray kernels' group-mask type (not re-exported)

        self._geomgroup = vec6(*(1 if g == TERRAIN_GROUP else 0 for g in range(6)))   # MuJoCo's geomgroup rule
        # on CUDA every Warp call runs on torch's current stream, so it is ordered with the caller's torch ops
        self._wstream = wp.stream_from_torch(self.device) if self._wdev.is_cuda else None
        self._graph = None
        if graph:
            with wp.ScopedDevice(self._wdev):
                self._substeps()                   # compile and load every kernel before the capture
                wp.synchronize_device(self._wdev)
                capture = wp.Stream(self._wdev) if self._wdev.is_cuda else None   # CUDA cannot capture stream 0
                with wp.ScopedStream(capture), wp.ScopedCapture() as cap:        # ScopedStream(None): no-op
                    self._substeps()
                self._graph = cap.graph
                mjw.reset_data(self.m, self.d)     # back to the initial state the warm-up stepped away from
                mjw.forward(self.m, self.d)
        wp.synchronize_device(self._wdev)          # put_model / put_data ran on Warp's own stream

    # ---- Warp plumbing -------------------------------------------------------------------------------------------
    def _stream(self) -> AbstractContextManager:
        """Scope of every Warp call: torch's current stream (CUDA) or the CPU device."""
        wp = self._wp
        return wp.ScopedStream(self._wstream) if self._wstream is not None else wp.ScopedDevice(self._wdev)

    def _substeps(self) -> None:
        """``substeps`` mjw.step calls, each followed by a copy of qpos / qvel into the substep records."""
        wp, mjw, d = self._wp, self._mjw, self.d
        nq, nv, N = self.model.nq, self.model.nv, self.num_envs
        rq, rv = self._rec_qpos.flatten(), self._rec_qvel.flatten()
        for s in range(self.substeps):
            mjw.step(self.m, d)
            wp.copy(rq, d.qpos.flatten(), dest_offset=s * N * nq, count=N * nq)
            wp.copy(rv, d.qvel.flatten(), dest_offset=s * N * nv, count=N * nv)

    # ---- stepping ------------------------------------------------------------------------------------------------
    def step(self, targets: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """Hold q* [N, 12] for ``substeps`` substeps -> qpos [N, S, nq], qvel [N, S, nv], blown-up robots [N]."""
        self._ctrl[:, self._act] = targets.detach().to(self.device, torch.float32)
        with self._stream():
            if self._graph is not None:
                self._wp.capture_launch(self._graph, stream=self._wstream)
            else:
                self._substeps()
        state = (self._qpos, self._qvel, self._qacc)
        bad = torch.stack([~(x.abs() <= MAXVAL).all(-1) for x in state]).any(0)   # [N]; NaN fails the <=
        qpos = self._rq.permute(1, 0, 2).clone(memory_format=torch.contiguous_format)    # [N, S, nq]
        qvel = self._rv.permute(1, 0, 2).clone(memory_format=torch.contiguous_format)    # [N, S, nv]
        if bad.any():                                                     # the one host read per control step
            self._restore(bad)
            qpos[bad] = self._qpos[bad, None]                             # restored state in every substep
            qvel[bad] = self._qvel[bad, None]
        return qpos, qvel, bad

    def _restore(self, bad: Tensor) -> None:
        """Put worlds ``bad`` [N] back to the model's defaults (MuJoCo's own reset of an unstable simulation)."""
        self._reset_mask.copy_(bad)
        with self._stream():
            self._mjw.reset_data(self.m, self.d, reset=self._wp_reset_mask)
            self._mjw.forward(self.m, self.d)

    def reset(self, ids: Tensor, qpos: Tensor, qvel: Tensor) -> None:
        """Reset robots ``ids`` [n] (all data to defaults, warm start too) into state qpos [n, nq], qvel [n, nv]."""
        i = ids.to(self.device)
        self._reset_mask.zero_()
        self._reset_mask[i] = True
        with self._stream():
            self._mjw.reset_data(self.m, self.d, reset=self._wp_reset_mask)
        q = qpos.to(self.device, torch.float32)
        self._qpos[i] = q
        self._qvel[i] = qvel.to(self.device, torch.float32)
        self._ctrl[i[:, None], self._act[None]] = q[:, self._jq]
        with self._stream():
            self._mjw.forward(self.m, self.d)

    def set_qvel(self, ids: Tensor, qvel: Tensor) -> None:
        self._qvel[ids.to(self.device)] = qvel.to(self.device, torch.float32)

    def set_physics(self, ids: Tensor, params: Tensor) -> None:
        """Write randomized parameters [n, 8] (``randomization.PARAM_NAMES`` order) into robots ``ids``."""
        i = ids.to(self.device)
        p = params.to(self.device, torch.float32)
        t = self.index.trunk_body
        self._mass[i, t] = self._mass0 + p[:, 0]                              # payload [kg]
        self._ipos[i, t] = self._ipos0 + p[:, 4:7]                            # CoM shift [m]
        kp = self._kp * p[:, 1] * p[:, 3]                                     # strength scales the whole PD torque
        kd = self._kd * p[:, 2] * p[:, 3]
        a = self._act[None]
        self._gain[i[:, None], a, 0] = kp[:, None]
        self._bias[i[:, None], a, 1] = -kp[:, None]
        self._bias[i[:, None], a, 2] = -kd[:, None]
        self._friction[i[:, None], self._robot_geoms[None], 0] = p[:, 7:8]
        g = self._mjw.SetConstGroup
        with self._stream():                       # subtree mass and the inverse weights of the new inertia
            self._mjw.set_const(self.m, self.d, groups=g.FIXED | g.INERT0)

    def set_boxes(self, ids: Tensor, centres: Tensor, halfs: Tensor) -> None:
        """Fill the terrain box slots of robots ``ids`` with boxes (centres, half sizes [n, K, 3])."""
        i = ids.to(self.device)[:, None]
        g = self._slots[None]
        h = halfs.to(self.device, torch.float32)
        c = centres.to(self.device, torch.float32)
        self._geom_pos[i, g] = c
        self._geom_xpos[i, g] = c       # MuJoCo Warp poses world geoms once (put_data), not in every kinematics pass
        self._geom_size[i, g] = h
        self._geom_aabb[i, g, 0] = 0.0                                        # (centre, half size) of the box
        self._geom_aabb[i, g, 1] = h
        self._geom_rbound[i, g] = h.norm(dim=-1)

    # ---- readouts ------------------------------------------------------------------------------------------------
    def qpos(self) -> Tensor:
        return self._qpos.clone()

    def qvel(self) -> Tensor:
        return self._qvel.clone()

    def site_pos(self) -> Tensor:
        return self._site_xpos.clone()                                         # [N, nsite, 3]

    def body_pos(self) -> Tensor:
        return self._xpos.clone()                                              # [N, nbody, 3]

    def site_mat(self, site: int) -> Tensor:
        if self._site_xmat is not None:
            return self._site_xmat[:, site].clone()                            # [N, 3, 3]
        return quat_to_matrix(self._site_xquat[:, site])  # pyright: ignore[reportOptionalSubscript]  (kept without xmat)

    def sensordata(self) -> Tensor:
        return self._sensordata.clone()

    def actuator_force(self) -> Tensor:
        return self._act_force[:, self._act]                                   # [N, 12]

    def cast_rays(self, ids: Tensor, origins: Tensor, dirs: Tensor) -> Tensor:
        """Distances [n, R] along unit ``dirs`` [n, R, 3] from ``origins`` [n, R, 3] to the terrain, -1 for a miss.

        ``mjw.rays`` against the terrain geom group (MuJoCo's ``geomgroup`` semantics) in each robot's world. It
        casts in every world, so worlds not in ``ids`` cast R dummy rays from the origin, which are dropped. The
        env's default sensor marches the terrain height function instead and calls this only with
        ``SensorCfg(raycast="mujoco")``.
        """
        wp, mjw = self._wp, self._mjw
        i = ids.to(self.device)
        R = origins.shape[1]
        pnt = torch.zeros(self.num_envs, R, 3, device=self.device)
        vec = torch.zeros(self.num_envs, R, 3, device=self.device)
        vec[..., 2] = -1.0
        pnt[i] = origins.to(self.device, torch.float32)
        vec[i] = dirs.to(self.device, torch.float32)
        with self._stream():
            dist = wp.zeros((self.num_envs, R), dtype=float)
            geomid = wp.zeros((self.num_envs, R), dtype=int)
            normal = wp.zeros((self.num_envs, R), dtype=wp.vec3)
            exclude = wp.full(R, -1, dtype=int)
            mjw.rays(self.m, self.d, wp.from_torch(pnt, dtype=wp.vec3), wp.from_torch(vec, dtype=wp.vec3),
                     self._geomgroup, True, exclude, dist, geomid, normal)
        return wp.to_torch(dist)[i].clone()


# pyright: reportAttributeAccessIssue=false, reportOptionalMemberAccess=false
# (mujoco is a C extension without type information; mjcf elements get their attributes at run time)
"""Simulator backends: N robots stepped natively, behind a small interface so a GPU simulator can be added later.

The task (``quadruped.py``) only talks to :class:`SimBackend`; :class:`MujocoBatchBackend` runs the N simulations
of one MjModel on MuJoCo's native threads with ``mujoco.batch.Batch`` (GIL released; docs/reference.md, "MuJoCo
facts") and gives each simulation its own randomized model fields through ``Batch.expand``.
"""

from __future__ import annotations

from typing import Protocol

import mujoco
import numpy as np
import torch
from mujoco import batch as mjbatch
from torch import Tensor

from dwqpp.envs.scene import TERRAIN_GROUP, SceneIndex


def _f32(a: np.ndarray) -> Tensor:
    """A float32 copy of a (float64) MuJoCo array as a tensor.

    ``Batch.bind``'s views of derived fields (``xpos``, ``sensordata``, ...) are read-only, which ``torch.from_numpy``
    warns about: NumPy casts those. Writable arrays (the state, the rollout records) keep torch's cast, as before.
    The env step costs the same either way within noise (N = 1024; ``docs/experiments.md``).
    """
    if a.flags.writeable:
        return torch.from_numpy(a).to(torch.float32)
    return torch.from_numpy(a.astype(np.float32))


class SimBackend(Protocol):
    """What the quadruped task needs from a simulator. All tensors are float32 on ``device``, rows = robots."""

    num_envs: int
    device: torch.device

    def step(self, targets: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """Hold joint targets q* [N, 12] for ``substeps`` PD substeps.

        Returns qpos [N, S, nq], qvel [N, S, nv] after each substep, and a [N] bool of robots whose physics went
        non-finite and were put back to a finite state by the simulator (the task must reset them).
        """
        ...

    def reset(self, ids: Tensor, qpos: Tensor, qvel: Tensor) -> None: ...

    def set_physics(self, ids: Tensor, params: Tensor) -> None: ...

    def qpos(self) -> Tensor: ...

    def qvel(self) -> Tensor: ...

    def set_qvel(self, ids: Tensor, qvel: Tensor) -> None: ...

    def site_pos(self) -> Tensor: ...

    def site_mat(self, site: int) -> Tensor: ...

    def body_pos(self) -> Tensor: ...

    def sensordata(self) -> Tensor: ...

    def actuator_force(self) -> Tensor: ...

    def cast_rays(self, ids: Tensor, origins: Tensor, dirs: Tensor) -> Tensor: ...

    def set_boxes(self, ids: Tensor, centres: Tensor, halfs: Tensor) -> None: ...


class MujocoBatchBackend:
    """``mujoco.batch.Batch`` backend: one persistent MjData per robot, native threads, per-robot model fields.

    Args:
        model: the compiled scene (robot + terrain).
        index: name lookups of the scene.
        num_envs: N.
        substeps: physics steps per control step.
        nthread: native threads (0 = all cores).
        kp, kd: nominal PD gains (randomization scales them).
    """

    def __init__(self, model: mujoco.MjModel, index: SceneIndex, num_envs: int, substeps: int, nthread: int,
                 kp: float, kd: float) -> None:
        self.model = model
        self.index = index
        self.num_envs = num_envs
        self.substeps = substeps
        self.device = torch.device("cpu")
        self.batch = mjbatch.Batch(model, num_envs, nthread=nthread, persistent=True)
        b = self.batch
        self._qpos = b.bind("qpos")                         # live [N, nq] float64 views
        self._qvel = b.bind("qvel")
        self._ctrl = b.bind("ctrl")
        self._time = b.bind("time")
        self._site_xpos = b.bind("site_xpos")
        self._site_xmat = b.bind("site_xmat")
        self._xpos = b.bind("xpos")
        self._sensordata = b.bind("sensordata")
        self._act_force = b.bind("actuator_force")
        self._expected_time = np.zeros(num_envs)
        self._kp, self._kd = kp, kd
        # per-robot model fields
        self._mass = b.expand("body_mass")
        self._ipos = b.expand("body_ipos")
        self._gain = b.expand("actuator_gainprm")
        self._bias = b.expand("actuator_biasprm")
        self._friction = b.expand("geom_friction")
        if len(index.box_slots):
            self._geom_pos = b.expand("geom_pos")
            self._geom_size = b.expand("geom_size")
            self._geom_aabb = b.expand("geom_aabb")
            self._geom_rbound = b.expand("geom_rbound")
        self._mass0 = model.body_mass[index.trunk_body]
        self._ipos0 = model.body_ipos[index.trunk_body].copy()
        self._stage = mujoco.mjtStage.mjSTAGE_VEL
        self._geomgroup = np.zeros(6, dtype=np.uint8)
        self._geomgroup[TERRAIN_GROUP] = 1
        self._rollout_out: dict | None = None

    # ---- stepping ------------------------------------------------------------------------------------------------
    def step(self, targets: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        self._ctrl[:, self.index.actuators] = targets.detach().to(torch.float64).numpy()
        rec = self.batch.rollout(self.substeps, record=("qpos", "qvel"), out=self._rollout_out)
        self._rollout_out = rec                                              # reuse the arrays
        self._expected_time += self.substeps * self.model.opt.timestep
        # MuJoCo resets an unstable simulation itself (warning "Nan, Inf or huge value"): its clock restarts.
        blown = self._time < self._expected_time - 0.5 * self.model.opt.timestep
        blown |= ~np.isfinite(self._qpos).all(1) | ~np.isfinite(self._qvel).all(1)
        if blown.any():
            self._expected_time[blown] = self._time[blown]
        qpos = _f32(rec["qpos"])                                            # [N, S, nq]
        qvel = _f32(rec["qvel"])                                            # [N, S, nv]
        return qpos, qvel, torch.from_numpy(blown)

    def reset(self, ids: Tensor, qpos: Tensor, qvel: Tensor) -> None:
        i = ids.numpy()
        self.batch.reset(i, stage=mujoco.mjtStage.mjSTAGE_NONE)
        self._qpos[i] = qpos.to(torch.float64).numpy()
        self._qvel[i] = qvel.to(torch.float64).numpy()
        self._ctrl[i[:, None], self.index.actuators[None]] = qpos[:, self.index.joint_qpos].to(torch.float64).numpy()
        self.batch.forward(i)
        self._expected_time[i] = self._time[i]

    def set_qvel(self, ids: Tensor, qvel: Tensor) -> None:
        self._qvel[ids.numpy()] = qvel.to(torch.float64).numpy()

    def set_physics(self, ids: Tensor, params: Tensor) -> None:
        """Write randomized parameters [n, 8] (``randomization.PARAM_NAMES`` order) into robots ``ids``."""
        i = ids.numpy()
        p = params.to(torch.float64).numpy()
        t = self.index.trunk_body
        self._mass[i, t] = self._mass0 + p[:, 0]
        self._ipos[i, t] = self._ipos0 + p[:, 4:7]
        kp = self._kp * p[:, 1] * p[:, 3]                                     # strength scales the whole PD torque
        kd = self._kd * p[:, 2] * p[:, 3]
        act = self.index.actuators
        self._gain[i[:, None], act[None], 0] = kp[:, None]
        self._bias[i[:, None], act[None], 1] = -kp[:, None]
        self._bias[i[:, None], act[None], 2] = -kd[:, None]
        self._friction[i[:, None], self.index.robot_geoms[None], 0] = p[:, 7:8]
        self.batch.set_const(i)

    def set_boxes(self, ids: Tensor, centres: Tensor, halfs: Tensor) -> None:
        """Fill the terrain box slots of robots ``ids`` with boxes (centres, half sizes [n, K, 3])."""
        i = ids.numpy()[:, None]
        g = self.index.box_slots[None]
        h = halfs.to(torch.float64).numpy()
        self._geom_pos[i, g] = centres.to(torch.float64).numpy()
        self._geom_size[i, g] = h
        self._geom_aabb[i, g, :3] = 0.0
        self._geom_aabb[i, g, 3:] = h
        self._geom_rbound[i, g] = np.linalg.norm(h, axis=-1)

    # ---- readouts ------------------------------------------------------------------------------------------------
    def qpos(self) -> Tensor:
        return _f32(self._qpos)

    def qvel(self) -> Tensor:
        return _f32(self._qvel)

    def site_pos(self) -> Tensor:
        return _f32(self._site_xpos)                                       # [N, nsite, 3]

    def body_pos(self) -> Tensor:
        return _f32(self._xpos)                                            # [N, nbody, 3]

    def site_mat(self, site: int) -> Tensor:
        return _f32(self._site_xmat[:, site]).reshape(-1, 3, 3)

    def sensordata(self) -> Tensor:
        return _f32(self._sensordata)

    def actuator_force(self) -> Tensor:
        return _f32(self._act_force[:, self.index.actuators])

    def cast_rays(self, ids: Tensor, origins: Tensor, dirs: Tensor) -> Tensor:
        """Distances [n, R] along unit ``dirs`` [n, R, 3] from ``origins`` [n, R, 3] to the terrain, -1 for a miss."""
        dist, _ = self.batch.ray(
            origins.to(torch.float64).numpy(), dirs.to(torch.float64).numpy(), geomgroup=self._geomgroup,
            ids=ids.numpy(),
        )
        return _f32(dist)

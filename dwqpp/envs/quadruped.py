"""A batched TorchRL env of a quadruped tracking velocity commands on procedural terrain (DreamWaQ++ Sec. 4).

N robots live in one MuJoCo world (the terrain grid) as N independent simulations stepped natively by a
:class:`~dwqpp.envs.backend.SimBackend`. The env is a thin :class:`~torchrl.envs.EnvBase` adapter over three rooms,
the dm_control way: :class:`~dwqpp.envs.physics.QuadrupedPhysics` (the simulation and its readouts),
:class:`~dwqpp.envs.task.LocomotionTask` (episode state, rewards, terminations, resets, curriculum) and
:class:`~dwqpp.envs.observe.Observer` (the observation keys of :mod:`dwqpp.envs.layout`). The paper's observation
pipeline (memory, bias, delay, noise, history) lives in :mod:`dwqpp.transforms`.
"""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDictBase
from torch import Tensor
from torchrl.data import Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from dwqpp import keys
from dwqpp.envs import layout
from dwqpp.envs.config import BACKENDS, INFO_KEYS, QuadrupedCfg
from dwqpp.envs.observations import PRIVILEGED_DIM
from dwqpp.envs.observe import Observer
from dwqpp.envs.physics import QuadrupedPhysics
from dwqpp.envs.task import LocomotionTask
from dwqpp.envs.terrain import TerrainData, generate_terrain

__all__ = ["BACKENDS", "INFO_KEYS", "QuadrupedCfg", "QuadrupedEnv"]


class QuadrupedEnv(EnvBase):
    """Velocity-tracking quadruped, ``batch_size=[N]``. Auto-reset by TorchRL's ``_reset`` mask, partial resets ok.

    Every tensor lives on ``cfg.device`` (the CPU, or the GPU of ``backend="warp"``), where the backend keeps the
    physics state. The random draws (commands, randomization, spawn, curriculum) come from one CPU generator and are
    moved there, so a seed gives the same episodes on every device. The episode state is ``env.task``'s, the
    simulation ``env.physics``'.

    Args:
        cfg: the task.
        terrain: a pre-built terrain (evaluation scenarios); by default generated from ``cfg.terrain``.
        seed: seeds the env's own generator (commands, randomization, spawn).
    """

    def __init__(self, cfg: QuadrupedCfg, *, terrain: TerrainData | None = None, seed: int = 0) -> None:
        super().__init__(batch_size=torch.Size([cfg.num_envs]), device=cfg.device)
        self.cfg = cfg
        self.generator = torch.Generator().manual_seed(seed)     # CPU: the same draws on every device
        self.terrain = (terrain if terrain is not None
                        else generate_terrain(cfg.terrain, rng=np.random.default_rng(seed)))
        self.physics = QuadrupedPhysics(cfg, self.terrain)
        self.task = LocomotionTask(cfg, self.physics, self.generator)
        self.observe = Observer(self.physics, self.task)
        self.sim, self.model, self.index = self.physics.sim, self.physics.model, self.physics.index
        self.dt = cfg.physics.control_dt
        self._last_obs: TensorDictBase | None = None
        self._make_specs()

    def _make_specs(self) -> None:
        N, S, A = self.cfg.num_envs, self.cfg.physics.substeps, self.cfg.robot.num_joints
        P, G = self.cfg.sensor.num_points, self.cfg.height_scan.num_points
        D = layout.PROPRIO_DIM
        obs = {
            layout.PROPRIO: Unbounded(_size(N, D)),
            layout.PROPRIO_SUBSTEPS: Unbounded(_size(N, S, D)),
            layout.IMU_QUAT: Unbounded(_size(N, 4)),
            layout.BASE_LIN_VEL: Unbounded(_size(N, 3)),
            layout.PRIVILEGED: Unbounded(_size(N, PRIVILEGED_DIM)),
            layout.HEIGHT_SCAN: Unbounded(_size(N, G)),
            layout.COMMAND_KEY: Unbounded(_size(N, 3)),
            keys.INFO: Composite({k: Unbounded(_size(N)) for k in INFO_KEYS}, shape=_size(N)),
        }
        if self.cfg.camera:
            obs |= {
                layout.POINTS: Unbounded(_size(N, P, 3)),
                layout.POINTS_MASK: Categorical(2, _size(N, P), dtype=torch.bool),
                layout.SENSOR_POSE: Unbounded(_size(N, 7)),
                layout.SCAN_AGE: Unbounded(_size(N), dtype=torch.int64),
                layout.SCAN_TIME: Unbounded(_size(N)),
            }
        dev = self.device
        self.observation_spec = Composite(obs, shape=_size(N)).to(dev)
        self.action_spec = Unbounded(_size(N, A), device=dev)         # the env clamps at +-cfg.action_clip itself
        self.reward_spec = Unbounded(_size(N, 1), device=dev)
        self.full_done_spec = Composite(
            done=Categorical(2, _size(N, 1), dtype=torch.bool),
            terminated=Categorical(2, _size(N, 1), dtype=torch.bool),
            truncated=Categorical(2, _size(N, 1), dtype=torch.bool),
            shape=_size(N),
        ).to(dev)

    def _set_seed(self, seed: int | None) -> None:
        self.generator.manual_seed(0 if seed is None else int(seed))

    # ------------------------------------------------------------------------------------------------ the rooms' API
    @property
    def reward_term_names(self) -> tuple[str, ...]:
        """Per-step reward terms, in weight order."""
        return self.task.rewards.names

    def pop_reward_terms(self) -> dict[str, float]:
        """Mean weighted (x dt) value of every reward term per robot-step since the last call, then reset.

        ``termination`` (paid once per fall) is not a per-step term; its share is the fall count x its weight x dt.
        """
        return self.task.rewards.pop_means()

    def set_reward_weights(self, weights: dict[str, float]) -> None:
        """Overwrite term weights (before x dt), e.g. from the Eq. 15 reward curriculum; unknown names raise."""
        self.task.rewards.set_weights(weights)

    def terrain_height(self, xy: Tensor) -> Tensor:
        """Exact terrain height under world points xy [..., 2] -> [...]."""
        return self.physics.terrain_height(xy)

    def teleport(self, ids: Tensor, qpos: Tensor, qvel: Tensor | None = None) -> None:
        """Put robots ``ids`` in state qpos [n, nq], qvel [n, nv] now, with their terrain boxes (tests, evaluation)."""
        self.task.teleport(ids, qpos, qvel)

    # ------------------------------------------------------------------------------------------------ EnvBase
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        N, S = self.cfg.num_envs, self.cfg.physics.substeps
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict["_reset"].reshape(N)
        else:
            mask = torch.ones(N, dtype=torch.bool, device=self.device)
        ids = mask.nonzero().squeeze(-1)
        if ids.numel():
            self.task.reset(ids)
        qpos, qvel = self.sim.qpos(), self.sim.qvel()
        if self._last_obs is None or ids.numel() == N:
            out = self.observe(qpos[:, None].expand(-1, S, -1), qvel[:, None].expand(-1, S, -1))
        else:   # partial reset: only the reset rows are observed anew, the others keep their last observation
            out = self._last_obs.clone()
            if ids.numel():
                out[ids] = self.observe(qpos[ids, None].expand(-1, S, -1), qvel[ids, None].expand(-1, S, -1),
                                        rows=ids)
        self._last_obs = out
        return out

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        targets, bad_action = self.task.before_step(tensordict["action"])
        qpos_s, qvel_s, blown = self.sim.step(targets)                               # [N, S, nq], [N, S, nv], [N]
        reward, terminated, truncated = self.task.after_step(qpos_s[:, -1], qvel_s[:, -1], blown | bad_action)
        out = self.observe(qpos_s, qvel_s)
        self._last_obs = out.copy()   # shallow: without the keys set below; _reset clones it before writing rows
        out.set("reward", reward[:, None])
        out.set("terminated", terminated[:, None])
        out.set("truncated", truncated[:, None])
        out.set("done", (terminated | truncated)[:, None])
        return out


def _size(*dims: int) -> torch.Size:
    """A spec shape (TorchRL annotates shapes as ``torch.Size``)."""
    return torch.Size(dims)

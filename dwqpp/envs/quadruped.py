"""A batched TorchRL env of a quadruped tracking velocity commands on procedural terrain (DreamWaQ++ Sec. 4).

N robots live in one MuJoCo world (the terrain grid) as N independent simulations stepped natively by a
:class:`~dwqpp.envs.backend.SimBackend`. The env emits the observation keys of :mod:`dwqpp.envs.layout`; the paper's
observation pipeline (memory, bias, delay, noise, history) lives in :mod:`dwqpp.transforms`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torch import Tensor
from torchrl.data import Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from dwqpp.envs import layout
from dwqpp.envs import rewards as R
from dwqpp.envs.backend import MujocoBatchBackend, SimBackend
from dwqpp.envs.box_slots import BoxSlotCfg, build_box_grid, select_boxes
from dwqpp.envs.commands import CommandCfg, sample_commands
from dwqpp.envs.observations import GRAVITY_WORLD, PRIVILEGED_DIM, base_state, privileged_obs, proprio_obs
from dwqpp.envs.randomization import RandomizationCfg, sample_physics
from dwqpp.envs.raycast import raycast_height_function
from dwqpp.envs.robot import RobotSpec, go1_spec
from dwqpp.envs.rotations import quat_from_euler, quat_to_matrix, rotate_inverse, yaw_of
from dwqpp.envs.scene import PhysicsCfg, build_scene
from dwqpp.envs.sensors import HeightScanCfg, SensorCfg, height_scan_offsets, livox_rays, sensor_rays
from dwqpp.envs.terrain import TerrainCfg, TerrainData, generate_terrain, height_at_packed, pack_cells
from dwqpp.envs.terrain_curriculum import update_levels

BACKENDS = ("mujoco", "warp")     # mujoco.batch on CPU threads (backend.py) | MuJoCo Warp (warp_backend.py)


@dataclass(frozen=True, kw_only=True)
class QuadrupedCfg:
    """Everything that defines the task. Variants: ``dataclasses.replace(cfg, num_envs=1024)``."""

    num_envs: int = 64
    robot: RobotSpec = field(default_factory=go1_spec)
    physics: PhysicsCfg = PhysicsCfg()
    terrain: TerrainCfg = TerrainCfg()
    randomization: RandomizationCfg = RandomizationCfg()
    rewards: R.RewardCfg = R.RewardCfg()
    commands: CommandCfg = CommandCfg()
    sensor: SensorCfg = SensorCfg()
    height_scan: HeightScanCfg = HeightScanCfg()
    camera: bool = True                   # ray-cast the exteroceptive sensor (False: blind env, no point keys)
    episode_length_s: float = 20.0        # time-out, marked as truncation [s]
    max_tilt: float = 1.0                 # terminate when the body tilts more than this [rad]
    # actions are clamped to +-this before they reach the robot and the rewards (0 = never): wide, so exploration noise
    # is not pinned (docs/reference.md, "Actions"), but a policy whose means run away (one run's action-rate cost
    # reached -3.6e6 per step, its std stayed 0.5-0.7) meets bounded costs; 10 x 0.25 rad is already past every Go1
    # joint range
    action_clip: float = 10.0
    curriculum: bool = True               # game-style terrain curriculum
    max_init_level: int = 0               # robots start on levels [0, max_init_level]
    spawn_xy: float = 0.5                 # spawn offset ~ U(-s, s) around the tile centre, per axis [m]
    spawn_yaw: float = float(np.pi)       # spawn heading ~ U(-s, s) [rad] (evaluation: 0, facing +x)
    spawn_line: float = 0.0               # evaluation: robot i spawns at y offset linspace(-l, l, N)[i] [m]
    nthread: int = 0                      # native physics threads (0 = all cores)
    box_slots: BoxSlotCfg | None = BoxSlotCfg()   # per-robot terrain boxes (None: every box in every simulation)
    backend: str = "mujoco"               # simulator, one of BACKENDS ("warp" needs pip install -e ".[gpu]")
    # Warp device of backend="warp" ("cpu", "cuda", "cuda:K"), where the env keeps its tensors too (backend="mujoco":
    # always the CPU)
    warp_device: str = "cpu"

    def __post_init__(self) -> None:
        if not (1 <= self.num_envs <= 65536):
            raise ValueError(f"num_envs must be in [1, 65536], got {self.num_envs}")
        if not (1.0 <= self.episode_length_s <= 3600.0):
            raise ValueError(f"episode_length_s must be in [1, 3600] s, got {self.episode_length_s}")
        if not (0.1 <= self.max_tilt <= np.pi):
            raise ValueError(f"max_tilt must be in [0.1, pi] rad, got {self.max_tilt}")
        if not (self.action_clip == 0.0 or 1.0 <= self.action_clip <= 1000.0):
            raise ValueError(f"action_clip must be 0 (never) or in [1, 1000], got {self.action_clip}")
        if not (0 <= self.max_init_level < self.terrain.num_levels):
            raise ValueError(f"max_init_level must be in [0, {self.terrain.num_levels - 1}], got {self.max_init_level}")
        if not (0.0 <= self.spawn_xy <= 10.0) or not (0.0 <= self.spawn_yaw <= np.pi):
            raise ValueError(f"spawn_xy must be in [0, 10] m and spawn_yaw in [0, pi] rad, got {self.spawn_xy}, "
                             f"{self.spawn_yaw}")
        if self.nthread < 0:
            raise ValueError(f"nthread must be >= 0, got {self.nthread}")
        if self.backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, got {self.backend!r}")
        dev = self.warp_device
        if not (dev == "cpu" or dev == "cuda" or (dev.startswith("cuda:") and dev[5:].isdigit())):
            raise ValueError(f"warp_device must be 'cpu', 'cuda' or 'cuda:K', got {dev!r}")
        if self.backend == "mujoco" and dev != "cpu":
            raise ValueError(f"warp_device={dev!r} needs backend='warp' (backend='mujoco' steps on CPU threads)")

    @property
    def device(self) -> torch.device:
        """Where the env's tensors live: the Warp device of ``backend="warp"``, else the CPU."""
        return torch.device(self.warp_device if self.backend == "warp" else "cpu")

    @property
    def max_episode_steps(self) -> int:
        return round(self.episode_length_s / self.physics.control_dt)


INFO_KEYS = ("calf_collisions", "thigh_collisions", "distance", "terrain_level", "nonfinite_resets", "box_overflow",
             "action_clipped")


class QuadrupedEnv(EnvBase):
    """Velocity-tracking quadruped, ``batch_size=[N]``. Auto-reset by TorchRL's ``_reset`` mask, partial resets ok.

    Every tensor lives on ``cfg.device`` (the CPU, or the GPU of ``backend="warp"``), where the backend keeps the
    physics state. The random draws (commands, randomization, spawn, curriculum) come from one CPU generator and are
    moved there, so a seed gives the same episodes on every device.

    Args:
        cfg: the task.
        terrain: a pre-built terrain (evaluation scenarios); by default generated from ``cfg.terrain``.
        seed: seeds the env's own generator (commands, randomization, spawn).
    """

    def __init__(self, cfg: QuadrupedCfg, *, terrain: TerrainData | None = None, seed: int = 0) -> None:
        dev = cfg.device
        super().__init__(batch_size=torch.Size([cfg.num_envs]), device=dev)
        self.cfg = cfg
        self._gen = torch.Generator().manual_seed(seed)           # CPU: the same draws on every device
        self.terrain = (terrain if terrain is not None
                        else generate_terrain(cfg.terrain, rng=np.random.default_rng(seed)))
        slots = cfg.box_slots.slots if cfg.box_slots is not None else None
        model, index = build_scene(cfg.robot, self.terrain, cfg.physics, box_slots=slots)
        self.model, self.index = model, index
        if cfg.backend == "warp":
            from dwqpp.envs.warp_backend import WarpBackend  # optional extra: imports mujoco_warp on construction

            self.sim: SimBackend = WarpBackend(model, index, cfg.num_envs, cfg.physics.substeps, cfg.robot.kp,
                                               cfg.robot.kd, device=cfg.warp_device)
        else:
            self.sim = MujocoBatchBackend(
                model, index, cfg.num_envs, cfg.physics.substeps, cfg.nthread, cfg.robot.kp, cfg.robot.kd
            )
        N, A = cfg.num_envs, cfg.robot.num_joints
        self._N, self._A, self._S = N, A, cfg.physics.substeps
        self.dt = cfg.physics.control_dt
        f32 = {"dtype": torch.float32, "device": dev}
        self._q0 = torch.tensor(cfg.robot.default_pose, **f32)
        self._jq = _as_index(index.joint_qpos, dev)                                     # a slice if contiguous
        self._jv = _as_index(index.joint_qvel, dev)
        self._gravity = torch.tensor(GRAVITY_WORLD, **f32)                              # [3]
        self._hf = torch.tensor(self.terrain.hfield, **f32)
        self._box = torch.tensor(self.terrain.box_raster, **f32)
        self._cells = pack_cells(self._hf, self._box)                                     # [R-1, C-1, 5]
        self._scan_xy = height_scan_offsets(cfg.height_scan).to(dev)                     # [G, 2]
        self._scan_xy_perp = torch.stack((-self._scan_xy[:, 1], self._scan_xy[:, 0]), -1)  # [G, 2] rotated +90 deg
        self._rays = sensor_rays(cfg.sensor).to(dev)                                     # [P, 3] sensor frame
        cam_pos = torch.as_tensor(model.site_pos[index.camera_site], **f32)
        cam_quat = torch.as_tensor(model.site_quat[index.camera_site], **f32)
        self._sensor_pose = torch.cat((cam_pos, cam_quat))                              # [7] body frame
        self._tile_origins = torch.tensor(self.terrain.tile_origins, **f32)              # [L, C, 3]
        self._weights = torch.tensor(cfg.rewards.weights, **f32) * self.dt
        self._names = cfg.rewards.term_names
        self._term_sums = torch.zeros(len(self._names), dtype=torch.float64, device=dev)  # Σ_steps of robot means
        self._term_steps = 0
        self._boxes = torch.tensor(self.terrain.boxes, **f32)                               # [M, 6]
        self._box_grid = (build_box_grid(self._boxes, cfg.box_slots.window)                 # [Gx, Gy, L] lists
                          if cfg.box_slots is not None else None)
        self._slot_xy = torch.full((cfg.num_envs, 2), float("inf"), device=dev)           # centre of each selection
        self._alloc_state()
        self._make_specs()

    # ------------------------------------------------------------------------------------------------ state / specs
    def _alloc_state(self) -> None:
        N, A, P, dev, g = self._N, self._A, self.cfg.sensor.num_points, self.device, self._gen

        def z(*shape: int, dtype: torch.dtype = torch.float32) -> Tensor:
            return torch.zeros(*shape, dtype=dtype, device=dev)

        self.actions = z(N, A)
        self.last_actions = z(N, A)
        self.last_actions2 = z(N, A)
        self.last_qd = z(N, A)
        self.commands = z(N, 3)
        self.physics_params = sample_physics(N, self.cfg.randomization, generator=g).to(dev)
        self.episode_step = z(N, dtype=torch.long)
        self.episode_start = z(N, dtype=torch.long)                # step an episode began at (staggered first ones)
        self.push = z(N, 3)
        self.push_age = z(N, dtype=torch.long)
        self.levels = torch.randint(0, self.cfg.max_init_level + 1, (N,), generator=g).to(dev)
        self.cols = torch.arange(N, device=dev) % self.terrain.tile_origins.shape[1]
        self.start_xy = z(N, 2)
        self.prev_foot = z(N, 4, 3)
        self.air_time = z(N, 4)                                    # [s] since each foot left the ground
        self.last_contact = z(N, 4, dtype=torch.bool)
        self.prev_calf = z(N, 4, dtype=torch.bool)
        self.prev_thigh = z(N, 4, dtype=torch.bool)
        self.points = z(N, P, 3)
        self.points_mask = z(N, P, dtype=torch.bool)
        self.scan_age = z(N, dtype=torch.long)
        self.scan_time = z(N)
        self.scan_phase = torch.randint(0, self.cfg.sensor.period_steps, (N,), generator=g).to(dev)
        self.scan_count = z(N, dtype=torch.long)
        self.info = {k: z(N) for k in INFO_KEYS}
        self._first_reset = True
        self._last_obs: TensorDictBase | None = None

    def _make_specs(self) -> None:
        N, S, A = self._N, self._S, self._A
        P, G = self.cfg.sensor.num_points, self.cfg.height_scan.num_points
        D = layout.PROPRIO_DIM
        obs = {
            layout.PROPRIO: Unbounded((N, D)),
            layout.PROPRIO_SUBSTEPS: Unbounded((N, S, D)),
            layout.IMU_QUAT: Unbounded((N, 4)),
            layout.BASE_LIN_VEL: Unbounded((N, 3)),
            layout.PRIVILEGED: Unbounded((N, PRIVILEGED_DIM)),
            layout.HEIGHT_SCAN: Unbounded((N, G)),
            layout.COMMAND_KEY: Unbounded((N, 3)),
            "info": Composite({k: Unbounded((N,)) for k in INFO_KEYS}, shape=(N,)),
        }
        if self.cfg.camera:
            obs |= {
                layout.POINTS: Unbounded((N, P, 3)),
                layout.POINTS_MASK: Categorical(2, (N, P), dtype=torch.bool),
                layout.SENSOR_POSE: Unbounded((N, 7)),
                layout.SCAN_AGE: Unbounded((N,), dtype=torch.int64),
                layout.SCAN_TIME: Unbounded((N,)),
            }
        dev = self.device
        self.observation_spec = Composite(obs, shape=(N,)).to(dev)
        self.action_spec = Unbounded((N, A), device=dev)         # the env clamps at +-cfg.action_clip itself
        self.reward_spec = Unbounded((N, 1), device=dev)
        self.full_done_spec = Composite(
            done=Categorical(2, (N, 1), dtype=torch.bool),
            terminated=Categorical(2, (N, 1), dtype=torch.bool),
            truncated=Categorical(2, (N, 1), dtype=torch.bool),
            shape=(N,),
        ).to(dev)

    def _set_seed(self, seed: int | None) -> None:
        self._gen.manual_seed(0 if seed is None else int(seed))

    @property
    def reward_term_names(self) -> tuple[str, ...]:
        """Per-step reward terms, in weight order."""
        return self._names

    def pop_reward_terms(self) -> dict[str, float]:
        """Mean weighted (x dt) value of every reward term per robot-step since the last call, then reset.

        ``termination`` (paid once per fall) is not a per-step term; its share is the fall count x its weight x dt.
        """
        n = self._term_steps
        out = {name: float(v) / n if n else float("nan") for name, v in zip(self._names, self._term_sums, strict=True)}
        self._term_sums.zero_()
        self._term_steps = 0
        return out

    def set_reward_weights(self, weights: dict[str, float]) -> None:
        """Overwrite term weights (before x dt), e.g. from the Eq. 15 reward curriculum; unknown names raise."""
        for name, w in weights.items():
            if name not in self._names:
                raise KeyError(f"unknown reward term {name!r}; terms are {self._names}")
            self._weights[self._names.index(name)] = w * self.dt

    # ------------------------------------------------------------------------------------------------ terrain
    def terrain_height(self, xy: Tensor) -> Tensor:
        """Exact terrain height under world points xy [..., 2] -> [...]."""
        t = self.terrain
        return height_at_packed(self._cells, t.origin, t.resolution, xy)

    # ------------------------------------------------------------------------------------------------ reset
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        N = self._N
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict["_reset"].reshape(N)
        else:
            mask = torch.ones(N, dtype=torch.bool, device=self.device)
        ids = mask.nonzero().squeeze(-1)
        if ids.numel():
            self._reset_robots(ids)
        qpos, qvel = self.sim.qpos(), self.sim.qvel()
        if self._last_obs is None or ids.numel() == N:
            out = self._observe(qpos[:, None].expand(-1, self._S, -1), qvel[:, None].expand(-1, self._S, -1))
        else:   # partial reset: only the reset rows are observed anew, the others keep their last observation
            out = self._last_obs.clone()
            if ids.numel():
                out[ids] = self._observe(qpos[ids, None].expand(-1, self._S, -1),
                                         qvel[ids, None].expand(-1, self._S, -1), rows=ids)
        self._last_obs = out
        return out

    def _reset_robots(self, ids: Tensor) -> None:
        n, g, cfg, dev = ids.numel(), self._gen, self.cfg, self.device
        qpos = self.sim.qpos()
        if cfg.curriculum and not self._first_reset:
            dist = (qpos[ids, :2] - self.start_xy[ids]).norm(dim=-1)
            # the distance asked for is over the time the episode was allotted: the first episodes after a
            # (re)start begin at a random step (staggered time-outs), so they are shorter than episode_length_s
            allotted_s = (cfg.max_episode_steps - self.episode_start[ids]).float() * self.dt    # [n]
            cmd_dist = self.commands[ids, :2].norm(dim=-1) * allotted_s
            self.levels[ids] = update_levels(self.levels[ids], dist, cmd_dist, self.terrain.tile_size,
                                             self.terrain.tile_origins.shape[0], generator=g)
        origin = self._tile_origins[self.levels[ids], self.cols[ids]]                      # [n, 3]
        xy = origin[:, :2] + (torch.rand(n, 2, generator=g).to(dev) * 2 - 1) * cfg.spawn_xy
        if cfg.spawn_line > 0 and self._N > 1:
            xy[:, 1] += (ids.float() / (self._N - 1) * 2 - 1) * cfg.spawn_line
        yaw = (torch.rand(n, generator=g).to(dev) * 2 - 1) * cfg.spawn_yaw
        new_qpos = torch.zeros(n, qpos.shape[1], device=dev)
        new_qpos[:, :2] = xy
        new_qpos[:, 2] = self.terrain_height(xy) + cfg.robot.spawn_height
        zero = torch.zeros(n, device=dev)
        new_qpos[:, 3:7] = quat_from_euler(zero, zero, yaw)
        new_qpos[:, self._jq] = self._q0
        self.physics_params[ids] = sample_physics(n, cfg.randomization, generator=g).to(dev)
        self.sim.set_physics(ids, self.physics_params[ids])
        self.sim.reset(ids, new_qpos, torch.zeros(n, self.model.nv, device=dev))
        self._refresh_boxes(ids, xy)
        self.commands[ids] = sample_commands(n, cfg.commands, generator=g).to(dev)
        for buf in (self.actions, self.last_actions, self.last_actions2, self.last_qd, self.push):
            buf[ids] = 0.0
        self.push_age[ids] = 0
        if self._first_reset:   # spread time-outs over the episode (legged_gym)
            self.episode_step[ids] = torch.randint(0, cfg.max_episode_steps, (n,), generator=g).to(dev)
        else:
            self.episode_step[ids] = 0
        self.episode_start[ids] = self.episode_step[ids]
        self.start_xy[ids] = xy
        self.prev_foot[ids] = self.sim.site_pos()[ids][:, self.index.foot_sites]
        self.prev_calf[ids] = False
        self.air_time[ids] = 0.0
        self.last_contact[ids] = False
        self.prev_thigh[ids] = False
        for k in ("calf_collisions", "thigh_collisions", "distance"):
            self.info[k][ids] = 0.0
        if cfg.camera:
            self.scan_phase[ids] = (torch.randint(0, cfg.sensor.period_steps, (n,), generator=g).to(dev)
                                    if self._first_reset else (-self.episode_step[ids]) % cfg.sensor.period_steps)
            self._scan(ids)
        self._first_reset = False

    def teleport(self, ids: Tensor, qpos: Tensor, qvel: Tensor | None = None) -> None:
        """Put robots ``ids`` in state qpos [n, nq], qvel [n, nv] now, with their terrain boxes (tests, evaluation)."""
        qvel = torch.zeros(ids.numel(), self.model.nv, device=self.device) if qvel is None else qvel
        self.sim.reset(ids, qpos, qvel)
        self._refresh_boxes(ids, qpos[:, :2])

    def _refresh_boxes(self, ids: Tensor, xy: Tensor) -> None:
        """Give robots ``ids`` the terrain boxes around ``xy`` [n, 2] (box_slots.py)."""
        slots = self.cfg.box_slots
        if slots is None:
            return
        centres, halfs, count = select_boxes(self._boxes, xy, slots.window, slots.slots, grid=self._box_grid)
        self.sim.set_boxes(ids, centres, halfs)
        self._slot_xy[ids] = xy
        self.info["box_overflow"][ids] = torch.maximum(self.info["box_overflow"][ids],
                                                       (count - slots.slots).clamp(min=0).float())

    # ------------------------------------------------------------------------------------------------ sensing
    def _scan(self, ids: Tensor) -> None:
        """Ray-cast the exteroceptive sensor of robots ``ids`` against the terrain only; body-frame points."""
        if ids.numel() == 0:
            return
        site = self.index.camera_site
        o = self.sim.site_pos()[ids, site]                                           # [n, 3] world
        Rs = self.sim.site_mat(site)[ids]                                            # [n, 3, 3]
        if self.cfg.sensor.kind == "livox":
            d_s = livox_rays(self.cfg.sensor.num_points, self.cfg.sensor.vfov_deg, self.scan_count[ids])
        else:
            d_s = self._rays.expand(ids.numel(), -1, -1)                            # [n, P, 3]
        d_w = torch.einsum("nij,npj->npi", Rs, d_s)                                  # [n, P, 3]
        if self.cfg.sensor.raycast == "mujoco":
            dist = self.sim.cast_rays(ids, o[:, None].expand_as(d_w), d_w)            # [n, P]
        else:
            dist = raycast_height_function(o, d_w, self.terrain_height, self.cfg.sensor.max_range,
                                           self.cfg.sensor.march_step)
        valid = (dist >= 0) & (dist <= self.cfg.sensor.max_range)
        p_w = o[:, None] + dist.clamp(min=0)[..., None] * d_w                        # [n, P, 3]
        qpos = self.sim.qpos()[ids]
        Rb = quat_to_matrix(qpos[:, 3:7])                                            # [n, 3, 3]
        p_b = torch.einsum("nji,npj->npi", Rb, p_w - qpos[:, None, :3])             # R^T (p - x)
        self.points[ids] = torch.where(valid[..., None], p_b, torch.zeros_like(p_b))
        self.points_mask[ids] = valid
        self.scan_age[ids] = 0
        self.scan_time[ids] = self.episode_step[ids].float() * self.dt
        self.scan_count[ids] += 1

    # ------------------------------------------------------------------------------------------------ step
    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        cfg = self.cfg
        a = tensordict["action"]
        if _all_finite(a):
            bad_action = torch.zeros(self._N, dtype=torch.bool, device=self.device)
        else:
            bad_action = ~torch.isfinite(a).all(-1)
            a = torch.nan_to_num(a, nan=0.0, posinf=0.0, neginf=0.0)
        if cfg.action_clip > 0:
            self.info["action_clipped"] = (a.abs() > cfg.action_clip).float().mean(-1)   # [N] share of joints
            a = a.clamp(-cfg.action_clip, cfg.action_clip)
        self.last_actions2.copy_(self.last_actions)
        self.last_actions.copy_(self.actions)
        self.actions.copy_(a)
        targets = self._q0 + cfg.robot.action_scale * a
        if cfg.box_slots is not None:                       # the boxes around where each robot starts this step
            xy0 = self.sim.qpos()[:, :2]
            moved = ((xy0 - self._slot_xy).abs().amax(-1) > cfg.box_slots.refresh).nonzero().squeeze(-1)
            if moved.numel():
                self._refresh_boxes(moved, xy0[moved])
        qpos_s, qvel_s, blown = self.sim.step(targets)                               # [N, S, nq], [N, S, nv], [N]
        blown = blown | bad_action
        self.episode_step += 1
        qpos, qvel = qpos_s[:, -1], qvel_s[:, -1]
        v, omega, g, _ = base_state(qpos, qvel)
        qd = qvel[:, self._jv]
        tau = self.sim.actuator_force()
        sd = self.sim.sensordata()
        calf = sd[:, self.index.sensor_calf] > 0                                     # [N, 4]
        thigh = sd[:, self.index.sensor_thigh] > 0
        trunk = (sd[:, self.index.sensor_trunk] > 0).any(-1)
        feet = self.sim.site_pos()[:, self.index.foot_sites]                         # [N, 4, 3]
        foot_vel = (feet - self.prev_foot) / self.dt
        contact = sd[:, self.index.sensor_foot] > 0                                  # [N, 4]
        self._first_contact, self._air_time_at_touchdown, self.air_time = R.foot_touchdowns(
            contact, self.last_contact, self.air_time, self.dt)
        self.last_contact = contact
        self.prev_foot = feet

        terms = self._reward_terms(v, omega, g, qd, tau, qpos, feet, foot_vel, calf, thigh)
        weighted = torch.stack(terms, -1) * self._weights                            # [N, terms], x dt
        reward = weighted.sum(-1)
        if _all_finite(weighted):                                                    # per-term logging
            self._term_sums += weighted.mean(0).double()
        else:                                                                        # blown-up robots are reset
            ok = torch.isfinite(weighted).all(-1)
            self._term_sums += (weighted[ok].sum(0) / max(int(ok.sum()), 1)).double()
        self._term_steps += 1
        if cfg.rewards.only_positive:
            reward = reward.clamp(min=0.0)
        self.last_qd = qd

        # counters for evaluation
        self.info["calf_collisions"] += (calf & ~self.prev_calf).sum(-1).float()
        self.info["thigh_collisions"] += (thigh & ~self.prev_thigh).sum(-1).float()
        self.prev_calf, self.prev_thigh = calf, thigh
        self.info["distance"] = (qpos[:, :2] - self.start_xy).norm(dim=-1)
        self.info["terrain_level"] = self.levels.float()

        if not _all_finite(qpos, qvel, reward):
            blown = blown | ~(torch.isfinite(qpos).all(-1) & torch.isfinite(qvel).all(-1) & torch.isfinite(reward))
        self.info["nonfinite_resets"] += blown.float()
        reward = torch.where(blown, torch.zeros_like(reward), reward)
        terminated = trunk | (g[:, 2] > -np.cos(cfg.max_tilt)) | blown
        if cfg.rewards.termination != 0.0:
            fell = terminated & ~blown
            reward = reward + (cfg.rewards.termination * self.dt) * fell.float()
        truncated = (self.episode_step >= cfg.max_episode_steps) & ~terminated

        self._resample_and_push(qvel)
        if cfg.camera:
            self.scan_age += 1
            due = ((self.episode_step + self.scan_phase) % cfg.sensor.period_steps == 0) & ~blown
            self._scan(due.nonzero().squeeze(-1))
        out = self._observe(qpos_s, qvel_s)
        self._last_obs = out.copy()   # shallow: without the keys set below; _reset clones it before writing rows
        out.set("reward", reward[:, None])
        out.set("terminated", terminated[:, None])
        out.set("truncated", truncated[:, None])
        out.set("done", (terminated | truncated)[:, None])
        return out

    def _reward_terms(self, v: Tensor, omega: Tensor, g: Tensor, qd: Tensor, tau: Tensor, qpos: Tensor,
                      feet: Tensor, foot_vel: Tensor, calf: Tensor, thigh: Tensor) -> list[Tensor]:
        cfg = self.cfg
        qdd = (qd - self.last_qd) / self.dt
        base_h = qpos[:, 2] - self.terrain_height(qpos[:, :2])
        foot_h = R.foot_clearance_height(feet, foot_vel[..., :2], self.terrain_height,
                                         cfg.rewards.foot_clearance_lookahead)         # [N, 4]
        a, a1, a2 = self.actions, self.last_actions, self.last_actions2
        moving = self.commands[:, :2].norm(dim=-1) > 0.1                              # [N] commanded to walk
        values = {
            "lin_vel_tracking": lambda: R.reward_lin_vel_tracking(self.commands[:, :2], v[:, :2]),
            "ang_vel_tracking": lambda: R.reward_ang_vel_tracking(self.commands[:, 2], omega[:, 2]),
            "lin_vel_z": lambda: R.cost_lin_vel_z(v[:, 2]),
            "ang_vel_xy": lambda: R.cost_ang_vel_xy(omega[:, :2]),
            "orientation": lambda: R.cost_orientation(g[:, :2]),
            "joint_acc": lambda: R.cost_joint_acc(qdd),
            "joint_power": lambda: R.cost_joint_power(tau, qd),
            "body_height": lambda: R.cost_body_height(base_h, cfg.robot.nominal_height),
            "foot_clearance": lambda: R.cost_foot_clearance(foot_h, foot_vel[..., :2],
                                                            cfg.rewards.foot_clearance_target,
                                                            cfg.rewards.foot_clearance_speed_cap),
            "action_rate": lambda: R.cost_action_rate(a, a1),
            "smoothness": lambda: R.cost_smoothness(a, a1, a2),
            "power_distribution": lambda: R.cost_power_distribution(tau, qd),
            "collision": lambda: R.cost_collision((calf.sum(-1) + thigh.sum(-1)).float()),
            "feet_air_time": lambda: R.reward_feet_air_time(self._air_time_at_touchdown, self._first_contact, moving),
            "feet_air_excess": lambda: R.cost_feet_air_excess(self.air_time, moving, cfg.rewards.feet_air_limit),
            "style_joint_torque": lambda: R.cost_joint_torque(tau),
            "style_joint_vel": lambda: R.cost_joint_vel(qd),
            "style_joint_acc": lambda: R.cost_joint_acc(qdd),
            "style_action_rate": lambda: R.cost_action_rate(a, a1),
            "style_smoothness": lambda: R.cost_smoothness(a, a1, a2),
        }
        zero = torch.zeros(self._N, device=self.device)
        return [values[n]() if self._weights[i] != 0 else zero for i, n in enumerate(self._names)]

    def _resample_and_push(self, qvel: Tensor) -> None:
        cfg, g = self.cfg, self._gen
        every = round(cfg.commands.resample_s / self.dt)
        ids = (self.episode_step % every == 0).nonzero().squeeze(-1)
        if ids.numel():
            self.commands[ids] = sample_commands(ids.numel(), cfg.commands, generator=g).to(self.device)
        self.push_age += 1
        self.push[self.push_age > round(1.0 / self.dt)] = 0.0                     # the push stays visible for 1 s
        rnd = cfg.randomization
        if rnd.enabled and rnd.push_vel > 0:
            every_p = round(rnd.push_interval_s / self.dt)
            ids = (self.episode_step % every_p == 0).nonzero().squeeze(-1)
            if ids.numel():
                dv = torch.zeros(ids.numel(), 3, device=self.device)
                dv[:, :2] = (torch.rand(ids.numel(), 2, generator=g).to(self.device) * 2 - 1) * rnd.push_vel
                qv = qvel[ids].clone()
                qv[:, :2] += dv[:, :2]
                self.sim.set_qvel(ids, qv)
                self.push[ids] = dv
                self.push_age[ids] = 0

    # ------------------------------------------------------------------------------------------------ observe
    def _observe(self, qpos_s: Tensor, qvel_s: Tensor, rows: Tensor | None = None) -> TensorDictBase:
        """Observations of all robots, or of ``rows`` only (qpos_s / qvel_s are then those rows' states)."""
        r = slice(None) if rows is None else rows
        N, S = qpos_s.shape[:2]
        quat_s = qpos_s[..., 3:7]
        g_s = rotate_inverse(quat_s, self._gravity.expand(N, S, 3))                    # [N, S, 3]
        omega_s = qvel_s[..., 3:6]
        q_rel_s = qpos_s[..., self._jq] - self._q0
        qd_s = qvel_s[..., self._jv]
        commands, actions = self.commands[r], self.actions[r]
        cmd_s = commands[:, None].expand(-1, S, -1)
        act_s = actions[:, None].expand(-1, S, -1)
        prop_s = proprio_obs(omega_s, g_s, cmd_s, q_rel_s, qd_s, act_s)               # [N, S, 45]
        qpos, omega, g = qpos_s[:, -1], omega_s[:, -1], g_s[:, -1]
        quat = qpos[:, 3:7]
        v = rotate_inverse(quat, qvel_s[:, -1, 0:3])                                   # body frame (base_state)
        yaw = yaw_of(quat)
        c, s = yaw.cos()[:, None, None], yaw.sin()[:, None, None]                      # [N, 1, 1]
        # world xy of the yaw-rotated grid: (c*ox - s*oy, s*ox + c*oy) + p, as p + c*(ox, oy) + s*(-oy, ox)
        xy = torch.addcmul(qpos[:, None, :2], c, self._scan_xy).addcmul_(s, self._scan_xy_perp)   # [N, G, 2]
        height_scan = self.terrain_height(xy) - qpos[:, 2:3]                          # [N, G]
        feet = self.sim.site_pos()[r][:, self.index.foot_sites]                       # [N, 4, 3]
        feet_b = rotate_inverse(quat[:, None].expand(-1, 4, -1), feet - qpos[:, None, :3])   # body frame
        contact = self.sim.sensordata()[r][:, self.index.sensor_foot] > 0
        priv = privileged_obs(v, omega, g, commands, q_rel_s[:, -1], qd_s[:, -1], actions, self.push[r],
                              feet_b, contact, self.physics_params[r])
        out = {     # prop_s, priv, height_scan and v are fresh tensors; the rest are views and are copied
            layout.PROPRIO: prop_s[:, -1].clone(),
            layout.PROPRIO_SUBSTEPS: prop_s,
            layout.IMU_QUAT: quat.clone(),
            layout.BASE_LIN_VEL: v,
            layout.PRIVILEGED: priv,
            layout.HEIGHT_SCAN: height_scan,
            layout.COMMAND_KEY: commands.clone(),
            "info": TensorDict({k: t[r].clone() for k, t in self.info.items()}, batch_size=[N]),
        }
        if self.cfg.camera:
            out |= {
                layout.POINTS: self.points[r].clone(),
                layout.POINTS_MASK: self.points_mask[r].clone(),
                layout.SENSOR_POSE: self._sensor_pose.expand(N, -1).clone(),
                layout.SCAN_AGE: self.scan_age[r].clone(),
                layout.SCAN_TIME: self.scan_time[r].clone(),
            }
        td = TensorDict(out, batch_size=[N])
        if not _all_finite(*(val for val in td.values(True, True) if val.is_floating_point())):
            for key, val in td.items(True, True):
                if val.is_floating_point() and not torch.isfinite(val).all():   # never reaches a reward or a loss
                    td.set(key, torch.nan_to_num(val, nan=0.0, posinf=0.0, neginf=0.0))
        return td


def _all_finite(*xs: Tensor) -> bool:
    """Whether every element of the float tensors xs is finite, from one sum per tensor.

    A NaN or an infinity makes its sum non-finite; a False may also be an overflow of finite values, so callers
    re-check element-wise when this is False. Much cheaper than ``torch.isfinite(x).all()`` on large tensors.
    """
    return bool(torch.isfinite(torch.stack([x.sum() for x in xs]).sum()))


def _as_index(idx: np.ndarray, device: torch.device) -> slice | Tensor:
    """An index array as a slice where it is a contiguous ascending range (a view instead of a gather)."""
    if len(idx) and (np.diff(idx) == 1).all():
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return torch.as_tensor(idx, device=device)

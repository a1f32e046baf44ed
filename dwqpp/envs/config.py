"""The task definition of :class:`~dwqpp.envs.quadruped.QuadrupedEnv`: one frozen dataclass, validated on creation."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from dwqpp.envs.box_slots import BoxSlotCfg
from dwqpp.envs.commands import CommandCfg
from dwqpp.envs.randomization import RandomizationCfg
from dwqpp.envs.rewards import RewardCfg
from dwqpp.envs.robot import RobotSpec, go1_spec
from dwqpp.envs.scene import PhysicsCfg
from dwqpp.envs.sensors import HeightScanCfg, SensorCfg
from dwqpp.envs.terrain import TerrainCfg

BACKENDS = ("mujoco", "warp")     # mujoco.batch on CPU threads (backend.py) | MuJoCo Warp (warp_backend.py)


@dataclass(frozen=True, kw_only=True)
class QuadrupedCfg:
    """Everything that defines the task. Variants: ``dataclasses.replace(cfg, num_envs=1024)``."""

    num_envs: int = 64
    robot: RobotSpec = field(default_factory=go1_spec)
    physics: PhysicsCfg = PhysicsCfg()
    terrain: TerrainCfg = TerrainCfg()
    randomization: RandomizationCfg = RandomizationCfg()
    rewards: RewardCfg = RewardCfg()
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
    spawn_yaw: float = float(np.pi)       # spawn heading ~ U(-s, s) [rad] (evaluation: 0.15 about +x)
    spawn_line: float = 0.0               # evaluation: robot i spawns at y offset linspace(-l, l, N)[i] [m]
    spawn_joint_noise: float = 0.0        # joints start at the default pose + N(0, s^2) [rad] (0: exactly there)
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
        if not (0.0 <= self.spawn_joint_noise <= 0.5):
            raise ValueError(f"spawn_joint_noise must be in [0, 0.5] rad, got {self.spawn_joint_noise}")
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

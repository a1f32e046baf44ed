# pyright: reportAttributeAccessIssue=false, reportOptionalMemberAccess=false
# (mujoco is a C extension without type information; mjcf elements get their attributes at run time)
"""Scene assembly with ``dm_control.mjcf``: terrain (heightfield + boxes) + robot + contact sensors."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from dm_control import mjcf

from dwqpp.envs.robot import RobotSpec
from dwqpp.envs.terrain import TerrainData
from dwqpp.envs.terrain_mesh import mujoco_hfield

TERRAIN_GROUP = 0          # geom group of the terrain: the only group the exteroceptive rays see
CONE_TYPES = ("pyramidal", "elliptic")


@dataclass(frozen=True, kw_only=True)
class PhysicsCfg:
    """MuJoCo settings: PD at 200 Hz inside mj_step, policy at 50 Hz (DreamWaQ++ Sec. Low-Level Control).

    The solver settings are the largest physics cost lever (docs/reference.md, "MuJoCo facts"); the defaults were
    chosen with ``benchmarks/sim_throughput.py`` so that trunk, head, thigh and calf contacts still register.
    """

    timestep: float = 0.005            # [s], 200 Hz
    substeps: int = 4                  # physics steps per policy step (50 Hz)
    cone: str = "pyramidal"
    iterations: int = 4                # Newton iterations
    ls_iterations: int = 6
    terrain_friction: float = 0.2      # MuJoCo takes the max of the two geoms: the robot's value decides

    def __post_init__(self) -> None:
        if not (0.0005 <= self.timestep <= 0.02):
            raise ValueError(f"timestep must be in [0.0005, 0.02] s, got {self.timestep}")
        if not (1 <= self.substeps <= 20):
            raise ValueError(f"substeps must be in [1, 20], got {self.substeps}")
        if self.cone not in CONE_TYPES:
            raise ValueError(f"cone must be one of {CONE_TYPES}, got {self.cone!r}")
        if self.iterations < 1 or self.ls_iterations < 1:
            raise ValueError(f"iterations and ls_iterations must be >= 1, got {self.iterations}, {self.ls_iterations}")
        if not (0.0 <= self.terrain_friction <= 2.0):
            raise ValueError(f"terrain_friction must be in [0, 2], got {self.terrain_friction}")

    @property
    def control_dt(self) -> float:
        return self.timestep * self.substeps


@dataclass(frozen=True)
class SceneIndex:
    """Addresses into MjModel / MjData arrays, looked up by name once."""

    joint_qpos: np.ndarray         # [12] qpos addresses of the actuated joints, action order
    joint_qvel: np.ndarray         # [12]
    actuators: np.ndarray          # [12] actuator ids, action order
    trunk_body: int
    foot_sites: np.ndarray         # [4]
    robot_geoms: np.ndarray        # all geoms of the robot (friction randomization)
    camera_site: int
    sensor_trunk: np.ndarray       # sensordata addresses of the "found" values: trunk + head
    sensor_thigh: np.ndarray       # [4]
    sensor_calf: np.ndarray        # [4]
    sensor_foot: np.ndarray        # [4]
    box_slots: np.ndarray          # [K] geom ids of the per-simulation terrain box slots (empty without slots)


def build_scene(robot: RobotSpec, terrain: TerrainData, physics: PhysicsCfg,
                box_slots: int | None = None) -> tuple[mujoco.MjModel, SceneIndex]:
    """Compile robot + terrain into one MjModel, and look up every index the env needs.

    With ``box_slots`` = K the model holds K placeholder boxes (``box_slots.py``: each simulation fills them with
    the terrain boxes near its robot) instead of every terrain box.
    """
    arena = mjcf.RootElement(model="dwqpp_scene")
    arena.compiler.autolimits = True
    arena.option.timestep = physics.timestep
    arena.option.cone = physics.cone
    arena.option.iterations = physics.iterations
    arena.option.ls_iterations = physics.ls_iterations
    arena.visual.map.znear = 0.01
    data01, size, pos = mujoco_hfield(terrain)
    rows, cols = data01.shape
    # elevation is written after compiling: the XML attribute is re-normalised and row-flipped (terrain.py docstring)
    arena.asset.add("hfield", name="terrain", nrow=rows, ncol=cols, size=list(size))
    common = dict(contype=1, conaffinity=0, group=TERRAIN_GROUP, friction=[physics.terrain_friction, 0.005, 0.0001])
    arena.worldbody.add("geom", name="terrain_hfield", type="hfield", hfield="terrain", pos=list(pos), **common)
    if box_slots is None:
        for i, (cx, cy, cz, hx, hy, hz) in enumerate(np.asarray(terrain.boxes, dtype=np.float64)):
            arena.worldbody.add("geom", name=f"terrain_box{i}", type="box", pos=[cx, cy, cz], size=[hx, hy, hz],
                                **common)
    else:
        # the world body's bounding-volume hierarchy is built at compile time from the placeholder poses; with
        # per-simulation box poses it would prune real contacts (the trunk's box and head were missed), so the
        # midphase is off and every world geom goes through the broadphase
        arena.option.flag.midphase = "disable"
        for i in range(box_slots):
            arena.worldbody.add("geom", name=f"terrain_slot{i}", type="box", pos=[0, 0, -100.0 - i],
                                size=[0.01, 0.01, 0.01], **common)
    arena.worldbody.add("light", pos=[0, 0, 10], dir=[0, 0, -1], directional=True)

    model_r = mjcf.from_path(robot.mjcf_path)
    prefix = model_r.model + "/"
    frame = arena.attach(model_r)
    frame.add("freejoint", name="root")
    for part in (*robot.trunk_geoms, *robot.thigh_geoms, *robot.calf_geoms, *robot.foot_geoms):
        arena.sensor.add("contact", name=f"contact_{part}", geom1=model_r.find("geom", part), data="found", num=1)
    model = mujoco.MjModel.from_xml_string(arena.to_xml_string(), assets=arena.get_assets())
    model.hfield_data[:] = data01.ravel()

    def sid(part: str) -> int:
        return int(model.sensor_adr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, f"contact_{part}")])

    def jid(name: str) -> int:
        return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, prefix + name)

    trunk = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, prefix + robot.trunk_body)
    robot_geoms = np.flatnonzero(model.geom_bodyid >= trunk)
    index = SceneIndex(
        joint_qpos=np.array([model.jnt_qposadr[jid(j)] for j in robot.joint_names]),
        joint_qvel=np.array([model.jnt_dofadr[jid(j)] for j in robot.joint_names]),
        actuators=np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, prefix + a)
                            for a in robot.actuator_names]),
        trunk_body=trunk,
        foot_sites=np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, prefix + s) for s in robot.foot_sites]),
        robot_geoms=robot_geoms,
        camera_site=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, prefix + robot.camera_site),
        sensor_trunk=np.array([sid(p) for p in robot.trunk_geoms]),
        sensor_thigh=np.array([sid(p) for p in robot.thigh_geoms]),
        sensor_calf=np.array([sid(p) for p in robot.calf_geoms]),
        sensor_foot=np.array([sid(p) for p in robot.foot_geoms]),
        box_slots=np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"terrain_slot{i}")
                            for i in range(box_slots or 0)], dtype=np.int64),
    )
    if (index.actuators < 0).any() or (index.foot_sites < 0).any() or index.camera_site < 0:
        raise ValueError(f"robot {robot.name}: an actuator, foot site or camera site named in the RobotSpec is missing")
    return model, index


def sensor_pose_in_body(model: mujoco.MjModel, index: SceneIndex) -> np.ndarray:
    """The exteroceptive sensor's pose in the trunk frame (the camera site is the trunk's), [7]:
    x, y, z [m], then the quaternion (w, x, y, z)."""
    return np.concatenate((model.site_pos[index.camera_site], model.site_quat[index.camera_site]))


def model_facts(robot: RobotSpec, physics: PhysicsCfg) -> dict[str, list]:
    """What a deployment needs from the robot's MJCF, as numbers: the exteroceptive sensor's pose in the trunk frame
    (x, y, z, qw, qx, qy, qz), and the range [rad] and armature [kg m^2] of the actuated joints, in action order."""
    from dwqpp.envs.terrain import TerrainCfg, single_tile_terrain

    terrain = single_tile_terrain("flat", cfg=TerrainCfg(num_levels=1, num_cols=1, tile_size=4.0, border_size=1.0,
                                                         platform_size=1.0), rng=np.random.default_rng(0))
    model, index = build_scene(robot, terrain, physics)
    dofs = index.joint_qvel                                          # [12] dof addresses, action order
    jids = [int(model.dof_jntid[d]) for d in dofs]
    return {"sensor_pose_in_body": [float(v) for v in sensor_pose_in_body(model, index)],
            "joint_range_rad": [[float(v) for v in model.jnt_range[j]] for j in jids],
            "armature": [float(model.dof_armature[d]) for d in dofs]}

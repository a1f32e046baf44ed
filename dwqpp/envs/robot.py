"""Robot specification: everything the task needs to know about a quadruped, so another model plugs in unchanged."""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources


@dataclass(frozen=True, kw_only=True)
class RobotSpec:
    """A quadruped model and its control constants (DreamWaQ++ Sec. Low-Level Control; docs/reference.md, "Unitree
    Go1").

    Names refer to elements of ``mjcf_path``; the scene prefixes them when it attaches the robot.
    Joint order is the action / observation order.
    """

    name: str
    mjcf_path: str                               # MJCF of the robot alone (no world), root body = ``trunk_body``
    joint_names: tuple[str, ...]                 # 12 actuated joints, action order
    actuator_names: tuple[str, ...]              # same order as joint_names
    default_pose: tuple[float, ...]              # q_default [rad], standing
    kp: float                                    # [N*m/rad]
    kd: float                                    # [N*m*s/rad]
    torque_limits: tuple[float, ...]             # [N*m], per joint
    action_scale: float                          # q* = q_default + action_scale * a
    trunk_body: str
    foot_geoms: tuple[str, ...]                  # FL, FR, RL, RR
    foot_sites: tuple[str, ...]
    calf_geoms: tuple[str, ...]
    thigh_geoms: tuple[str, ...]
    trunk_geoms: tuple[str, ...]                 # trunk and head: contact with them ends the episode
    camera_site: str                             # exteroceptive sensor mount, optical axis = site x axis
    spawn_height: float                          # base height above the terrain at reset [m]
    nominal_height: float                        # desired base height for the body-height reward [m]

    def __post_init__(self) -> None:
        n = len(self.joint_names)
        for field in ("actuator_names", "default_pose", "torque_limits"):
            if len(getattr(self, field)) != n:
                raise ValueError(f"{field} must have {n} entries (one per joint), got {len(getattr(self, field))}")
        if not (self.kp > 0 and self.kd >= 0):
            raise ValueError(f"kp must be > 0 and kd >= 0, got kp={self.kp}, kd={self.kd}")
        if self.action_scale <= 0:
            raise ValueError(f"action_scale must be > 0, got {self.action_scale}")
        for field in ("foot_geoms", "foot_sites", "calf_geoms", "thigh_geoms"):
            if len(getattr(self, field)) != 4:
                raise ValueError(f"{field} must name 4 elements (FL, FR, RL, RR), got {getattr(self, field)}")

    @property
    def num_joints(self) -> int:
        return len(self.joint_names)


_LEGS = ("FL", "FR", "RL", "RR")


def go1_spec() -> RobotSpec:
    """Unitree Go1: Kp 25, Kd 0.7, torque limits 23.7 / 23.7 / 35.55 N*m, legged_gym pose.

    Parameters: docs/reference.md, "Unitree Go1".
    """
    joints = tuple(f"{leg}_{part}_joint" for leg in _LEGS for part in ("hip", "thigh", "calf"))
    pose = []
    for leg in _LEGS:
        pose += [0.1 if leg[1] == "L" else -0.1, 0.8 if leg[0] == "F" else 1.0, -1.5]
    return RobotSpec(
        name="go1",
        mjcf_path=str(resources.files("dwqpp.envs") / "assets" / "go1.xml"),
        joint_names=joints,
        actuator_names=tuple(j.removesuffix("_joint") for j in joints),
        default_pose=tuple(pose),
        kp=25.0,
        kd=0.7,
        torque_limits=(23.7, 23.7, 35.55) * 4,
        action_scale=0.25,
        trunk_body="trunk",
        foot_geoms=tuple(f"{leg}_foot" for leg in _LEGS),
        foot_sites=tuple(f"{leg}_foot" for leg in _LEGS),
        calf_geoms=tuple(f"{leg}_calf" for leg in _LEGS),
        thigh_geoms=tuple(f"{leg}_thigh" for leg in _LEGS),
        trunk_geoms=("trunk", "head"),
        camera_site="depth_camera",
        spawn_height=0.36,
        nominal_height=0.30,
    )

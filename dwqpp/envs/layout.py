"""Observation layout shared by the env, the transforms and the networks.

o^p_t (DreamWaQ++ Sec. The Proposed Learning Framework; DreamWaQ observation) is 45 numbers, already scaled:

    [0:3]   omega      body angular velocity          x ANG_VEL_SCALE     [rad/s]
    [3:6]   gravity    gravity direction, body frame  (unit vector)
    [6:9]   command    (vx, vy, yaw rate)             x COMMAND_SCALE
    [9:21]  q          joint positions - default      x JOINT_POS_SCALE   [rad]
    [21:33] qd         joint velocities               x JOINT_VEL_SCALE   [rad/s]
    [33:45] action     last action a_{t-1}            (unscaled policy output)

Noise given in physical units (docs/reference.md, "Observation noise") must be multiplied by the same scale.
"""

from __future__ import annotations

PROPRIO_DIM = 45
NUM_ACTIONS = 12

OMEGA = slice(0, 3)
GRAVITY = slice(3, 6)
COMMAND = slice(6, 9)
JOINT_POS = slice(9, 21)
JOINT_VEL = slice(21, 33)
LAST_ACTION = slice(33, 45)

ANG_VEL_SCALE = 0.25
LIN_VEL_SCALE = 2.0
JOINT_POS_SCALE = 1.0
JOINT_VEL_SCALE = 0.05
COMMAND_SCALE = (LIN_VEL_SCALE, LIN_VEL_SCALE, ANG_VEL_SCALE)

HEIGHT_SCAN_DIM = 187  # 17 x 11 grid, docs/reference.md, "Height grid"

# TensorDict keys written by the env (the full table, with what each transform requires: docs/keys.md).
PROPRIO = "proprio"                      # [N, 45]
PROPRIO_SUBSTEPS = "proprio_substeps"    # [N, S, 45] o^p after each physics substep, newest last ([:, -1] == proprio)
POINTS = "points"                        # [N, P, 3] latest scan, body frame at scan time (true extrinsic)
POINTS_MASK = "points_mask"              # [N, P] bool, False for missed rays (their points are 0, never inf/NaN)
SENSOR_POSE = "sensor_pose"              # [N, 7] sensor pose in the body frame: xyz + quaternion (w, x, y, z)
SCAN_AGE = "scan_age"                    # [N] int64, control steps since `points` was measured (0 = fresh)
SCAN_TIME = "scan_time"                  # [N] float32, episode time at which `points` was measured [s]
IMU_QUAT = "imu_quat"                    # [N, 4] base orientation in the world frame (w, x, y, z)
BASE_LIN_VEL = "base_lin_vel"            # [N, 3] ground-truth body-frame linear velocity [m/s], unscaled
PRIVILEGED = "privileged"                # [N, D_priv] critic state
HEIGHT_SCAN = "height_scan"              # [N, 187] terrain height relative to the base, unscaled [m]
COMMAND_KEY = "command"                  # [N, 3] (vx, vy, yaw rate), unscaled

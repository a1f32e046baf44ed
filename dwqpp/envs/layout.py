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

from dwqpp import keys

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

# TensorDict keys written by the env, re-exported from dwqpp.keys (which names every key; shapes: docs/keys.md)
PROPRIO = keys.PROPRIO
PROPRIO_SUBSTEPS = keys.PROPRIO_SUBSTEPS
POINTS = keys.POINTS
POINTS_MASK = keys.POINTS_MASK
SENSOR_POSE = keys.SENSOR_POSE
SCAN_AGE = keys.SCAN_AGE
SCAN_TIME = keys.SCAN_TIME
IMU_QUAT = keys.IMU_QUAT
BASE_LIN_VEL = keys.BASE_LIN_VEL
PRIVILEGED = keys.PRIVILEGED
HEIGHT_SCAN = keys.HEIGHT_SCAN
COMMAND_KEY = keys.COMMAND

"""Every TensorDict key the rooms exchange, by name (shapes and conventions: docs/keys.md).

The env writes the observation keys, the transforms add the history and the memory, the rollout noise writes the
latent noise and the AdaBoot mask, the policy writes its distribution and latents, and the losses read them. Code
names a key through this module, never as a string literal, so a rename is one edit. TorchRL's own keys (``action``,
``sample_log_prob``, ``advantage``, ``value_target``, ``state_value``, ``done``, ``reward``) are TorchRL's.
"""

from __future__ import annotations

# written by the env (dwqpp/envs/observe.py)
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
COMMAND = "command"                      # [N, 3] (vx, vy, yaw rate), unscaled
INFO = "info"                            # sub-TensorDict of [N] counters (envs/config.py: INFO_KEYS)

# written by the observation transforms (dwqpp/transforms/)
PROPRIO_HISTORY = "proprio_history"      # [N, H, 45] o^{p,H}_t, newest last
MEMORY_POINTS = "memory_points"          # [N, K*P, 3] Eq. 2-3, current body frame, newest scan first
MEMORY_MASK = "memory_mask"              # [N, K*P] bool
MEMORY_AGE = "memory_age"                # [N, K*P] control steps since each point's scan

# written by the rollout noise (training/build.py: RolloutNoise), replayed by the update
EPS_P = "eps_p"                          # [N, z_p] eps ~ N(0, I) of z^p = mu_p + sigma_p eps
EPS_PE = "eps_pe"                        # [N, z_pe] the same for z^pe
BOOT_MASK = "boot_mask"                  # [N, 1] bool, AdaBoot (Eq. 7): the actor reads v_hat where True

# written by the policy (dwqpp/modules/policy.py)
LOC = "loc"                              # [N, A] action mean
SCALE = "scale"                          # [N, A] action std
V_HAT = "v_hat"                          # [N, 3] estimated body-frame velocity (Eq. 6)
Z_P = "z_p"                              # [N, z_p] proprioceptive latent
Z_E = "z_e"                              # [N, z_e] exteroceptive latent
Z_PE = "z_pe"                            # [N, z_pe] fused latent
MU_P, SIGMA_P = "mu_p", "sigma_p"        # [N, z_p] each, the proprioceptive posterior
MU_PE, SIGMA_PE = "mu_pe", "sigma_pe"    # [N, z_pe] each, the fused posterior
O_NEXT_HAT = "o_next_hat"                # [N, 45] reconstructed next observation (Eq. 8)
H_HAT = "h_hat"                          # [N, 187] reconstructed height scan (Eq. 9)

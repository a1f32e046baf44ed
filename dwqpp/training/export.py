"""Export of the deployed path (encoders + actor) to TorchScript and ONNX, with the robot-side contract."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import torch

from dwqpp import keys
from dwqpp.envs import layout
from dwqpp.modules.policy import ActionAndVelocity, DeployedPolicy
from dwqpp.training.build import make_agent
from dwqpp.training.config import TrainCfg

OUTPUTS = ("action", "v_hat")                    # the exported graph's outputs, in order


def deployed_policy(cfg: TrainCfg, model_state: dict) -> DeployedPolicy:
    """The deterministic deployed path of a trained agent: tensors in, action mean out."""
    agent = make_agent(cfg, seed=cfg.seed)
    agent.loss.load_state_dict(model_state)
    pm = agent.policy_module
    return DeployedPolicy(pm.encoder, pm.actor).eval()


def example_inputs(cfg: TrainCfg, batch: int = 1, *, generator: torch.Generator | None = None) -> tuple:
    """Inputs of the deployed policy, shaped as on the robot: (proprio, history[, memory points, memory mask])."""
    g = generator if generator is not None else torch.Generator().manual_seed(0)
    H, D = cfg.obs.history.length, layout.PROPRIO_DIM
    proprio = torch.randn(batch, D, generator=g)
    hist = torch.randn(batch, H, D, generator=g)
    if cfg.blind:
        return proprio, hist
    kp = cfg.obs.memory.num_scans * cfg.env.sensor.num_points
    pts = torch.randn(batch, kp, 3, generator=g)
    mask = torch.rand(batch, kp, generator=g) > 0.2
    return proprio, hist, pts, mask


def input_names(cfg: TrainCfg) -> list[str]:
    """The exported graph's inputs, in order: proprio and its history, and (not blind) the memory's points and mask."""
    return [keys.PROPRIO, keys.PROPRIO_HISTORY] + ([] if cfg.blind else [keys.MEMORY_POINTS, keys.MEMORY_MASK])


SCHEMA_VERSION = 2      # contract.json; 2: v_hat output, sensor pose and ray pattern as numbers, the conventions


def contract(cfg: TrainCfg) -> dict:
    """Everything a robot-side runtime needs to feed the exported policy and apply its actions (docs/deployment.md)."""
    from dwqpp.envs.scene import model_facts
    from dwqpp.envs.sensors import sensor_rays

    r, s, ph = cfg.env.robot, cfg.env.sensor, cfg.env.physics
    facts = model_facts(r, ph)
    dt = ph.control_dt
    extero = None if cfg.blind else {
        "memory_scans": cfg.obs.memory.num_scans,
        "points_per_scan": s.num_points,
        "sensor_kind": s.kind,
        "sensor_rate_hz": 1.0 / (s.period_steps * dt),
        "max_range_m": s.max_range,
        "sensor_pose_in_body": [round(v, 6) for v in facts["sensor_pose_in_body"]],
        "sensor_pose_format": "x, y, z [m], then the quaternion (w, x, y, z) of the sensor frame in the body frame",
        "ray_directions_in_sensor_frame": [[round(float(v), 6) for v in d] for d in sensor_rays(s)],
        "ray_convention": "unit vectors in the sensor frame, the optical axis along +x; points = range * direction",
        "points_frame": "a scan's points in the body frame at the time of the scan: R_b^T (p_world - x_b)",
        "masked_points": "a ray without a return (beyond max_range) is masked: mask False and its point exactly 0",
        "memory_order": "newest scan first, K scans of points_per_scan points; each stored point re-expressed in the "
                        "current body frame (Eq. 2-3)",
        "memory_update": "every control step: p <- p + (R_anchor^T R_now) v_hat dt, with v_hat the v_hat output of "
                         "the previous policy call and dt = 1 / control_rate_hz; a scan measured at this step enters "
                         "before this step's policy call, as slot 0, re-expressing the others and resetting p to 0",
        "memory_initial_state": "at reset: the scan measured at reset in slot 0, the other slots empty (masked), p = 0",
        "memory_when_stale": "no scan for 2 sensor periods: the memory is emptied (all masked), the policy then runs "
                             "as with missing exteroception",
    }
    return {
        "schema_version": SCHEMA_VERSION,
        "robot": r.name,
        "joint_order": list(r.joint_names),
        "default_pose_rad": list(r.default_pose),
        "kp": r.kp,
        "kd": r.kd,
        "torque_limits_nm": list(r.torque_limits),
        "joint_range_rad": facts["joint_range_rad"],
        "armature": facts["armature"],
        "action": ("q_target = default_pose + action_scale * clamp(action, -action_clip, action_clip)" if
                   cfg.env.action_clip > 0 else "q_target = default_pose + action_scale * action (never clipped)"),
        "action_scale": r.action_scale,
        "action_clip": cfg.env.action_clip,      # 0: never clipped; last_action in the observation is the clamped one
        "control_rate_hz": 1.0 / dt,
        "pd_rate_hz": 1.0 / ph.timestep,
        "pd_law": "tau = kp (q_target - q) - kd qd at pd_rate_hz, clipped at torque_limits_nm",
        "observation": {
            "proprio_layout": {"omega": [0, 3], "gravity": [3, 6], "command": [6, 9],
                               "joint_pos_minus_default": [9, 21], "joint_vel": [21, 33], "last_action": [33, 45]},
            "scales": {"omega": layout.ANG_VEL_SCALE, "command": list(layout.COMMAND_SCALE),
                       "joint_pos": layout.JOINT_POS_SCALE, "joint_vel": layout.JOINT_VEL_SCALE},
            "conventions": {
                "omega": "body-frame angular velocity (the gyro) [rad/s]",
                "gravity": "unit gravity direction in the body frame, R^T (0, 0, -1), R from the IMU quaternion",
                "imu_quaternion": "(w, x, y, z), base orientation in the world frame (z up)",
                "command": "(v_x [m/s], v_y [m/s], yaw rate [rad/s]) in the body frame",
                "last_action": "the previous policy action after the clamp (what the robot executed), 0 at reset",
            },
            "history_length": cfg.obs.history.length,
            "history_order": "oldest first, newest last; at reset all slots hold the first observation",
        },
        "commands_trained": dataclasses.asdict(cfg.env.commands),
        "simulator": {"engine": "MuJoCo", "timestep_s": ph.timestep, "substeps": ph.substeps, "cone": ph.cone,
                      "solver_iterations": ph.iterations, "ls_iterations": ph.ls_iterations,
                      "terrain_friction": ph.terrain_friction, "mjcf": r.mjcf_path},
        "exteroception": extero,
        "inputs": input_names(cfg),
        "outputs": dict(zip(OUTPUTS, ("[N, 12] action mean (deterministic policy)",
                                      "[N, 3] estimated body-frame linear velocity [m/s], integrated by the memory"),
                            strict=True)),
    }


def export(cfg: TrainCfg, model_state: dict, out_dir: Path, sensor_pose: list[float] | None = None,
           weights: str | None = None) -> dict[str, Path]:
    """Write policy.pt (TorchScript), policy.onnx and contract.json; returns their paths.

    ``weights`` (e.g. ``"raw"``, ``"ema (decay 0.99)"``: :func:`~dwqpp.training.checkpoint.read_policy`) is
    written into the contract, so a deployed file says which of a checkpoint's weights it holds.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    net = ActionAndVelocity(deployed_policy(cfg, model_state)).eval()
    inputs = example_inputs(cfg)
    names = input_names(cfg)
    with torch.no_grad():
        scripted = torch.jit.trace(net, inputs, check_trace=False)
    paths = {"torchscript": out_dir / "policy.pt", "onnx": out_dir / "policy.onnx",
             "contract": out_dir / "contract.json"}
    scripted.save(str(paths["torchscript"]))  # pyright: ignore[reportAttributeAccessIssue]
    torch.onnx.export(net, inputs, str(paths["onnx"]), input_names=names, output_names=list(OUTPUTS),
                      dynamic_axes={n: {0: "batch"} for n in [*names, *OUTPUTS]}, opset_version=17, dynamo=False)
    c = contract(cfg)
    if sensor_pose is not None and c["exteroception"] is not None:
        c["exteroception"]["sensor_pose_in_body"] = sensor_pose
    if weights is not None:
        c["weights"] = weights
    paths["contract"].write_text(json.dumps(c, indent=2))
    return paths


def check_onnx(cfg: TrainCfg, model_state: dict, onnx_path: Path, batch: int = 8,
               inputs: tuple | None = None) -> float:
    """Max |ONNX - PyTorch| of the action and v_hat over ``inputs`` (default: ``batch`` random ones), onnxruntime."""
    import onnxruntime as ort

    net = ActionAndVelocity(deployed_policy(cfg, model_state)).eval()
    if inputs is None:
        inputs = example_inputs(cfg, batch, generator=torch.Generator().manual_seed(1))
    with torch.no_grad():
        ref = [t.numpy() for t in net(*inputs)]
    sess = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    names = input_names(cfg)
    out = sess.run(list(OUTPUTS), {n: x.numpy() for n, x in zip(names, inputs, strict=True)})
    return float(max(abs(o - r).max() for o, r in zip(out, ref, strict=True)))

"""Export of the deployed path (encoders + actor) to TorchScript and ONNX, with the robot-side contract."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import torch
from torch import nn

from dwqpp import keys
from dwqpp.envs import layout
from dwqpp.modules.policy import DeployedPolicy
from dwqpp.training.build import make_agent
from dwqpp.training.config import TrainCfg


def deployed_policy(cfg: TrainCfg, model_state: dict) -> nn.Module:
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


def contract(cfg: TrainCfg) -> dict:
    """Everything a robot-side runtime needs to feed the exported policy and apply its actions."""
    r, s = cfg.env.robot, cfg.env.sensor
    return {
        "robot": r.name,
        "joint_order": list(r.joint_names),
        "default_pose_rad": list(r.default_pose),
        "kp": r.kp,
        "kd": r.kd,
        "torque_limits_nm": list(r.torque_limits),
        "action": ("q_target = default_pose + action_scale * clamp(action, -action_clip, action_clip)" if
                   cfg.env.action_clip > 0 else "q_target = default_pose + action_scale * action (never clipped)"),
        "action_scale": r.action_scale,
        "action_clip": cfg.env.action_clip,      # 0: never clipped; last_action in the observation is the clamped one
        "control_rate_hz": 1.0 / cfg.env.physics.control_dt,
        "pd_rate_hz": 1.0 / cfg.env.physics.timestep,
        "observation": {
            "proprio_layout": {"omega": [0, 3], "gravity": [3, 6], "command": [6, 9],
                               "joint_pos_minus_default": [9, 21], "joint_vel": [21, 33], "last_action": [33, 45]},
            "scales": {"omega": layout.ANG_VEL_SCALE, "command": list(layout.COMMAND_SCALE),
                       "joint_pos": layout.JOINT_POS_SCALE, "joint_vel": layout.JOINT_VEL_SCALE},
            "history_length": cfg.obs.history.length,
            "history_order": "oldest first, newest last",
        },
        "exteroception": None if cfg.blind else {
            "memory_scans": cfg.obs.memory.num_scans,
            "points_per_scan": s.num_points,
            "memory_order": "newest scan first; each scan re-projected into the current body frame (Eq. 2-3)",
            "sensor_rate_hz": 1.0 / (s.period_steps * cfg.env.physics.control_dt),
            "sensor": dataclasses.asdict(s),
            "sensor_pose_in_body": "depth_camera site of the robot MJCF (xyz, wxyz)",
        },
        "inputs": [keys.PROPRIO, keys.PROPRIO_HISTORY] + ([] if cfg.blind else [keys.MEMORY_POINTS, keys.MEMORY_MASK]),
        "output": "action [N, 12]",
    }


def export(cfg: TrainCfg, model_state: dict, out_dir: Path, sensor_pose: list[float] | None = None,
           weights: str | None = None) -> dict[str, Path]:
    """Write policy.pt (TorchScript), policy.onnx and contract.json; returns their paths.

    ``weights`` (e.g. ``"raw"``, ``"ema (decay 0.99)"``: :func:`~dwqpp.training.checkpoint.read_policy`) is
    written into the contract, so a deployed file says which of a checkpoint's weights it holds.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    net = deployed_policy(cfg, model_state)
    inputs = example_inputs(cfg)
    names = contract(cfg)["inputs"]
    with torch.no_grad():
        scripted = torch.jit.trace(net, inputs, check_trace=False)
    paths = {"torchscript": out_dir / "policy.pt", "onnx": out_dir / "policy.onnx",
             "contract": out_dir / "contract.json"}
    scripted.save(str(paths["torchscript"]))  # pyright: ignore[reportAttributeAccessIssue]
    torch.onnx.export(net, inputs, str(paths["onnx"]), input_names=names, output_names=["action"],
                      dynamic_axes={n: {0: "batch"} for n in [*names, "action"]}, opset_version=17, dynamo=False)
    c = contract(cfg)
    if sensor_pose is not None and c["exteroception"] is not None:
        c["exteroception"]["sensor_pose_in_body"] = sensor_pose
    if weights is not None:
        c["weights"] = weights
    paths["contract"].write_text(json.dumps(c, indent=2))
    return paths


def check_onnx(cfg: TrainCfg, model_state: dict, onnx_path: Path, batch: int = 8,
               inputs: tuple | None = None) -> float:
    """Max |action_onnx - action_torch| over ``inputs`` (default: ``batch`` random ones), onnxruntime on CPU."""
    import onnxruntime as ort

    net = deployed_policy(cfg, model_state)
    if inputs is None:
        inputs = example_inputs(cfg, batch, generator=torch.Generator().manual_seed(1))
    with torch.no_grad():
        ref = net(*inputs).numpy()
    sess = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    feeds = {n: x.numpy() for n, x in zip(contract(cfg)["inputs"], inputs, strict=True)}
    out = sess.run(["action"], feeds)[0]
    return float(abs(out - ref).max())

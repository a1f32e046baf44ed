"""The runtime around the released exports: it walks the project's Go1 from raw states alone, and bad sensor input
gives finite targets with the fault flagged."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import torch

from dwqpp.deploy import Runtime
from dwqpp.envs.quadruped import QuadrupedEnv
from dwqpp.envs.terrain import TerrainCfg


def _drive(export_dir: Path, cfg, steps: int = 150, vx: float = 0.5) -> tuple[float, bool]:
    """The runtime drives the project env (flat, nominal physics) from raw states; (mean v_x of the last half, fell)."""
    commands = dataclasses.replace(cfg.env.commands, lin_vel_x=(vx, vx), lin_vel_y=(0.0, 0.0), yaw_rate=(0.0, 0.0),
                                   min_norm=0.0, resample_s=1e6)
    env_cfg = dataclasses.replace(cfg.env, num_envs=2, nthread=1, curriculum=False, commands=commands, spawn_yaw=0.0,
                                  terrain=TerrainCfg(num_levels=1, num_cols=1, proportions=(1.0,) + (0.0,) * 7),
                                  randomization=dataclasses.replace(cfg.env.randomization, enabled=False))
    env = QuadrupedEnv(env_cfg, seed=0)
    td = env.reset()
    rt = Runtime(export_dir, num_robots=2)
    ph, task = env.physics, env.task
    vs, fell = [], False
    for k in range(steps):
        qpos, qvel = env.sim.qpos().numpy(), env.sim.qvel().numpy()
        new = (task.scan_age == 0).numpy()
        targets, faults = rt.step(qpos[:, ph.jq], qvel[:, ph.jv], qpos[:, 3:7], qvel[:, 3:6], task.commands.numpy(),
                                  now=k * rt.dt, points=task.points.numpy() if new.any() else None,
                                  mask=task.points_mask.numpy() & new[:, None], scan_time=k * rt.dt)
        assert np.isfinite(targets).all() and not faults.nonfinite
        td["action"] = torch.as_tensor((targets - ph.q0.numpy()) / rt.scale)
        td = env.step(td)["next"]
        fell |= bool(td["terminated"].any())
        vs.append(td["base_lin_vel"][:, 0].numpy())
    return float(np.mean(vs[steps // 2:])), fell


@pytest.mark.parametrize("name", ["dreamwaqpp", "dreamwaq_blind"])
def test_runtime_walks_the_go1_from_raw_states(exports, name: str) -> None:
    v, fell = _drive(*exports[name])
    assert not fell and v > 0.3, (v, fell)                                     # commanded 0.5 m/s


def test_bad_sensor_input_gives_finite_targets_and_flags(exports) -> None:
    export_dir, _ = exports["dreamwaqpp"]
    rt = Runtime(export_dir)
    q0, P = rt.q0[None], rt.points_per_scan
    quat, zero3, cmd = np.float32([[1, 0, 0, 0]]), np.zeros((1, 3), np.float32), np.float32([[0.5, 0, 0]])
    pts = np.tile(np.float32([1.0, 0.0, -0.3]), (1, P, 1))
    targets, f = rt.step(q0, np.zeros((1, 12)), quat, zero3, cmd, now=0.0, points=pts)
    assert np.isfinite(targets).all() and not f.any
    bad_q = q0.copy()
    bad_q[0, 3] = np.nan
    targets, f = rt.step(bad_q, np.full((1, 12), np.inf), quat, zero3, cmd, now=0.02)
    assert np.isfinite(targets).all() and f.nonfinite == ["joint_pos", "joint_vel"]
    targets, f = rt.step(q0 + 10.0, np.zeros((1, 12)), np.float32([[0, 0, 0, 0]]), zero3, cmd, now=0.04)
    assert np.isfinite(targets).all() and f.joints_out_of_range and "quat (zero norm)" in f.nonfinite
    targets, f = rt.step(q0, np.zeros((1, 12)), quat, zero3, cmd, now=0.06, points=pts, scan_time=-1.0)
    assert np.isfinite(targets).all() and "clock went back" in f.scan_rejected
    nan_pts = pts.copy()
    nan_pts[0, :3] = np.nan
    targets, f = rt.step(q0, np.zeros((1, 12)), quat, zero3, cmd, now=0.08, points=nan_pts)
    assert np.isfinite(targets).all() and "points" in f.nonfinite and not f.scan_rejected
    assert rt.memory is not None
    _, mask, _ = rt.memory.readout()
    assert not mask[0, :3].any() and mask[0, 3:P].all()                      # the NaN points count as missed rays
    stale_at = 0.08 + 2 * rt.sensor_period + 0.02                            # the cloud stops arriving
    targets, f = rt.step(q0, np.zeros((1, 12)), quat, zero3, cmd, now=stale_at)
    assert np.isfinite(targets).all() and f.memory_stale and not rt.memory.readout()[1].any()
    rt.reset()
    targets, f = rt.step(q0, np.zeros((1, 12)), quat, zero3, cmd, now=10.0)        # a new episode without a scan
    assert np.isfinite(targets).all() and f.memory_stale


def test_old_contract_is_refused(tmp_path: Path, exports) -> None:
    import json
    import shutil

    export_dir, _ = exports["dreamwaq_blind"]
    shutil.copytree(export_dir, tmp_path / "old")
    c = json.loads((tmp_path / "old" / "contract.json").read_text())
    c["schema_version"] = 1
    (tmp_path / "old" / "contract.json").write_text(json.dumps(c))
    with pytest.raises(ValueError, match="re-export it"):
        Runtime(tmp_path / "old")
